# The paper's base protocol in its own code, YADE (Dang & Meguid, Table 1 and Section 3), for the benchmark
# that sets sievepack's step against it (sievepack/studies/bench_yade.py, docs/bench.md). Run by:
#   SP_N=2000 SP_SEED=1 SP_OUT=yade.json yade -j 1 -n -x studies/yade/base_protocol.py
# Mono spheres r 0.0153 m in a walled 1.0 x 0.3 m box, batches of 2 % of N every 5000 steps, released from
# z = 4 m, gravity, NewtonIntegrator's local damping 0.2, linear law (FrictMat), stop at unbalanced force
# (Eq. 10) <= 0.01 once every sphere is in. Written for this repository; only YADE's public API is used.
import json
import os
import random
import time

from yade import pack, utils

N = int(os.environ.get("SP_N", "2000"))
SEED = int(os.environ.get("SP_SEED", "1"))
OUT = os.environ.get("SP_OUT", "yade.json")
R = 0.0153
WIDTH, DEPTH, DROP = 1.0, 0.3, 4.0
BATCH = max(1, round(0.02 * N))
EVERY = 5000
CHECK = 1000
THRESHOLD = 0.01

random.seed(SEED)
grains = O.materials.append(FrictMat(young=15e6, poisson=0.5, frictionAngle=radians(18), density=2600, label="grains"))
box = O.materials.append(FrictMat(young=15e6, poisson=0.2, frictionAngle=0.0, density=2600, label="box"))
# the floor and four sides as infinite planes
O.bodies.append([utils.wall(0, axis=2, sense=1, material=box),
                 utils.wall(0, axis=0, sense=1, material=box), utils.wall(WIDTH, axis=0, sense=-1, material=box),
                 utils.wall(0, axis=1, sense=1, material=box), utils.wall(DEPTH, axis=1, sense=-1, material=box)])

inserted = [0]
done = [None]


def add_batch():
    if inserted[0] >= N:
        return
    n = min(BATCH, N - inserted[0])
    sp = pack.SpherePack()
    # overlap-free in a layer 2.5 diameters thick at the drop height, a radius clear of the sides
    sp.makeCloud((R, R, DROP), (WIDTH - R, DEPTH - R, DROP + 5 * R), rMean=R, rRelFuzz=0, num=n, seed=SEED * 100003 + inserted[0])
    for c, r in sp:
        O.bodies.append(utils.sphere(c, r, material=grains))
    inserted[0] += len(sp)


def check():
    if inserted[0] >= N and O.iter > last_insert() + EVERY and unbalancedForce() <= THRESHOLD:
        done[0] = O.iter
        O.pause()


def last_insert():
    return EVERY * ((N + BATCH - 1) // BATCH - 1)


O.engines = [
    ForceResetter(),
    # verlet distance given: the first step has no spheres, from which YADE would set it to 0 (a sort every step)
    InsertionSortCollider([Bo1_Sphere_Aabb(), Bo1_Wall_Aabb()], verletDist=0.5 * R),
    InteractionLoop([Ig2_Sphere_Sphere_ScGeom(), Ig2_Wall_Sphere_ScGeom()],
                    [Ip2_FrictMat_FrictMat_FrictPhys()],
                    [Law2_ScGeom_FrictPhys_CundallStrack()]),
    NewtonIntegrator(gravity=(0, 0, -9.81), damping=0.2),
    PyRunner(command="add_batch()", iterPeriod=EVERY, initRun=True),
    PyRunner(command="check()", iterPeriod=CHECK),
]
O.dt = 0.5 * R * (2600 / 15e6) ** 0.5  # half the P-wave time step of one sphere, r sqrt(rho / E): 1.0e-4 s
t0 = time.time()
O.run(int(5e6), wait=True)
wall = time.time() - t0
spheres = [b for b in O.bodies if isinstance(b.shape, Sphere)]
with open(OUT, "w") as f:
    json.dump({"n": len(spheres), "steps": O.iter, "stopped_at": done[0], "wall_s": wall, "dt": O.dt,
               "unbalanced": unbalancedForce(), "threads": O.numThreads,
               "spheres": [[b.state.pos[0], b.state.pos[1], b.state.pos[2], b.shape.radius] for b in spheres]}, f)
