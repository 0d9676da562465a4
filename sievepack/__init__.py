"""sievepack: a sieve analysis in, a stable DEM specimen (LAMMPS or LIGGGHTS) and its metrics out."""
__version__ = "0.1.0"
