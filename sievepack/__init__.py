"""sievepack: a sieve analysis in, a stable LIGGGHTS specimen and its metrics out."""
__version__ = "0.1.0"
