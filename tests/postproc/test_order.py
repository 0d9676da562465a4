"""Bond order (freud): a crystal reads solid-like, a random packing does not, a thin bed has no core value."""
import numpy as np
import pytest

from postproc.order import CORE_WARNING_FRACTION, NEIGHBOUR_FACTOR, Q_THRESHOLD, SOLID_BONDS, bond_order, order_metrics


def fcc(cells: int, a: float = 1.0) -> np.ndarray:
    base = np.array([[0, 0, 0], [0.5, 0.5, 0], [0.5, 0, 0.5], [0, 0.5, 0.5]])
    grid = np.array([[i, j, k] for i in range(cells) for j in range(cells) for k in range(cells)], float)
    return ((grid[:, None, :] + base[None]) * a).reshape(-1, 3)


def random_packing(n: int, radius: float, size: float, seed: int) -> np.ndarray:
    """Random sequential addition of hard spheres, up to 100 n tries."""
    rng = np.random.default_rng(seed)
    pts = np.empty((n, 3))
    count = 0
    for p in rng.random((100 * n, 3)) * size:
        if count == 0 or np.min(np.sum((pts[:count] - p) ** 2, axis=1)) >= (2 * radius) ** 2:
            pts[count] = p
            count += 1
            if count == n:
                break
    return pts[:count]


def test_fcc_crystal_is_all_solid_like():
    pts = fcc(6)
    r = np.full(len(pts), 1 / np.sqrt(8))  # touching spheres: d = a / sqrt(2)
    m = order_metrics(pts, r, core_box=((1, 4), (1, 4), (1, 4)))
    assert m["solid_fraction_core"] == 1.0 and m["solid_fraction"] > 0.9
    assert m["q6_mean_core"] == pytest.approx(0.575, abs=0.01)  # Steinhardt q6 of FCC
    assert "partly crystalline" in m["warning"]


def test_periodic_sides_make_every_crystal_sphere_solid_like():
    pts = fcc(5)
    m = order_metrics(pts, np.full(len(pts), 1 / np.sqrt(8)), lengths=(5.0, 5.0))
    assert m["solid_fraction"] == 1.0


def test_random_packing_is_not_solid_like():
    pts = random_packing(800, 0.5, 11.0, 3)  # solid fraction 0.31, near the RSA limit of 0.38
    r = np.full(len(pts), 0.5)
    m = order_metrics(pts, r, core_box=((2, 9), (2, 9), (2, 9)))
    assert m["n_core"] > 100
    assert m["solid_fraction_core"] < 0.01 and m["solid_fraction"] < 0.01
    assert "warning" not in m


def test_a_jittered_crystal_loses_its_order_gradually():
    rng = np.random.default_rng(1)
    pts = fcc(6)
    r = np.full(len(pts), 1 / np.sqrt(8))
    core = ((1, 4), (1, 4), (1, 4))
    fractions = [order_metrics(pts + rng.normal(0, s, pts.shape), r, core)["solid_fraction_core"]
                 for s in (0.02, 0.08, 0.2)]
    assert fractions[0] > 0.95 and fractions[2] < 0.1 and fractions[0] >= fractions[1] >= fractions[2]


def test_no_core_box_means_no_core_value_with_the_reason():
    pts = fcc(3)
    m = order_metrics(pts, np.full(len(pts), 1 / np.sqrt(8)), core_box=None)
    assert m["solid_fraction_core"] is None and m["q6_mean_core"] is None and "bed too thin" in m["core_note"]


def test_warning_threshold_is_five_percent():
    assert CORE_WARNING_FRACTION == 0.05


@pytest.mark.solver
def test_a_real_deposit_is_a_random_packing(tmp_path):
    # A bed about 10 diameters deep (periodic sides, so the core box spans the whole footprint),
    # deposited by the default protocol: local damping must leave it random.
    from conftest import SMALL_SCENE
    from sievepack.runner import run_scene

    m = run_scene(SMALL_SCENE, ["gsd.radius=0.005", "box.width=0.08", "box.depth=0.08", "box.sides=periodic",
                                "particles.count=1000", "insertion.drop_height=0.2", "insertion.interval_steps=4000"],
                  out=tmp_path / "deep", progress=False, plots=False)
    order = m["order"]
    assert m["stable"] and order["n_core"] > 300
    assert order["solid_fraction_core"] < CORE_WARNING_FRACTION and "warning" not in order
    assert 0.35 < order["q6_mean_core"] < 0.5  # random packings; FCC would read 0.575


@pytest.mark.parametrize("noise", [0.0, 0.05, 0.1, 0.15, 0.3])
@pytest.mark.parametrize("periodic", [False, True])
def test_solid_bond_counts_are_freuds_solid_liquid_counts(noise, periodic):
    # our bond test replaces freud's SolidLiquid for speed; it must count the same bonds
    import freud

    from postproc.pairs import pairs_within

    a = np.sqrt(2.0)
    cells = np.array([[x, y, z] for x in range(6) for y in range(6) for z in range(6)]) * a
    basis = np.array([[0, 0, 0], [0.5, 0.5, 0], [0.5, 0, 0.5], [0, 0.5, 0.5]]) * a
    rng = np.random.default_rng(7)
    pos = (cells[:, None, :] + basis[None]).reshape(-1, 3) + rng.normal(0, noise, (len(cells) * 4, 3))
    r = 0.5 * (1 + rng.uniform(-0.1, 0.1, len(pos)))
    lengths = (6 * a, 6 * a) if periodic else None
    mine = bond_order(pos, r, lengths)
    ours = mine["bonds"]
    i, j, vec = pairs_within(pos, r, NEIGHBOUR_FACTOR, lengths)
    qi, qj = np.concatenate([i, j]), np.concatenate([j, i])
    o = np.argsort(qi, kind="stable")
    nlist = freud.locality.NeighborList.from_arrays(len(r), len(r), qi[o], qj[o], np.concatenate([vec, -vec])[o])
    box = freud.box.Box(6 * a, 6 * a, 100.0)
    box.periodic = (periodic, periodic, False)
    centred = box.wrap(pos - [3 * a, 3 * a, 3 * a]) if periodic else pos - [3 * a, 3 * a, 3 * a]
    sl = freud.order.SolidLiquid(l=6, q_threshold=Q_THRESHOLD, solid_threshold=SOLID_BONDS, normalize_q=True)
    sl.compute((box, centred.astype(np.float32)), neighbors=nlist)
    assert np.array_equal(ours, np.asarray(sl.num_connections))
    # our closed-form q6m against freud's Steinhardt: the same q6 per sphere (freud works in single precision, on positions it wraps itself)
    st = freud.order.Steinhardt(l=6)
    st.compute((box, centred.astype(np.float32)), neighbors=nlist)
    assert np.allclose(mine["q6"], np.asarray(st.particle_order, float), atol=1e-4, equal_nan=True)
