"""sievepack's grain-size-distribution package: sieve tables in, particle-size distributions out.

This is *not* the PyPI package ``gsd`` (a molecular-dynamics trajectory format);
``tests/gsd/test_import.py`` checks that this one is imported.

All sizes inside the package are diameters in metres; percentages are 0-100.
"""
from gsd.errors import GsdInputError
from gsd.table import SieveTable, load_table, table_from_rows
from gsd.convert import RULES, number_fractions, mass_fractions, convert
from gsd.sample import sample_diameters, stratified_diameters
from gsd.discrete import discretise, Discretisation
from gsd.grading import grading_metrics, passing_curve

__all__ = [
    "GsdInputError", "SieveTable", "load_table", "table_from_rows",
    "RULES", "number_fractions", "mass_fractions", "convert",
    "sample_diameters", "stratified_diameters", "discretise", "Discretisation",
    "grading_metrics", "passing_curve",
]
