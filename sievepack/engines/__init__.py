"""The solvers sievepack can drive, by engine.name: each is one module of this package."""
from sievepack.engines.base import Engine
from sievepack.engines.lammps import Lammps
from sievepack.engines.liggghts import Liggghts

ENGINES: dict[str, Engine] = {e.name: e for e in (Liggghts(), Lammps())}
