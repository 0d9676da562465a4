"""The benchmark's sizes, read by the runs (sievepack.studies.bench) and the document (bench_doc) alike."""

GROWTH_N = (1000, 5000, 20000, 50000)  # spheres of the growth table's beds
GROWTH_STEPS = 1000  # steps each growth bed is timed over
NEIGHBOUR_BATCHES = 2  # batches of each neighbour-list comparison
SCALING_RANKS = (16, 64, 128, 512)  # ranks the scaling estimate is written for
SCALING_N = (100_000, 1_000_000)  # spheres of the scaling estimate
TODAY_GROWTH_STEPS = 1000  # steps each mono bed of "Cost against N today" is timed over
TODAY_GRADED_BATCHES = 2  # batches each graded bed of it is timed over
