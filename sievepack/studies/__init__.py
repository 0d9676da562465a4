"""What measures runs rather than makes them: the parametric studies against the paper (study, paper),
the accuracy study (accuracy), rolling resistance's (rolling), the impact check's study (impact), the
benchmark (bench, bench_doc) and the demo (demo). Each drives the product (sievepack.runner and
below); no product module imports this package (tests/sievepack/test_layers.py), and the CLI
dispatches to both."""
