"""Section and plan pictures draw exactly the spheres they say, at their true cut size."""
import numpy as np
import pytest

from postproc.dumps import last_frame
from postproc.pictures import draw_section, section_cut, top_slab


def test_cut_radius_and_touching_spheres():
    y = np.array([0.0, 0.0, 1.0, 0.5])
    r = np.array([1.0, 0.5, 1.0, 0.25])
    idx, rho = section_cut(y, r, 0.75)
    # Sphere 1 ends before the plane; sphere 3 only touches it (cut radius 0) and is not drawn.
    assert idx.tolist() == [0, 2]
    np.testing.assert_allclose(rho, [np.sqrt(1 - 0.75 ** 2), np.sqrt(1 - 0.25 ** 2)])


def test_top_slab_is_ordered_lowest_first():
    z = np.array([0.5, 0.1, 0.9, 0.7])
    r = np.full(4, 0.05)
    idx = top_slab(z, r, 0.0, 0.95, 0.3)
    assert idx.tolist() == [3, 2]


@pytest.mark.solver
def test_section_of_a_run_draws_every_cut_sphere_and_no_other(small_run):
    import matplotlib.pyplot as plt

    out, result = small_run
    fr = last_frame(out / "atoms.dump")
    x, y, z, r = fr["x"], fr["y"], fr["z"], fr["radius"]
    footprint = tuple(tuple(b) for b in result["footprint_m"])
    plane = 0.5 * (footprint[1][0] + footprint[1][1])
    expected = [(x[i], z[i], (r[i] ** 2 - (y[i] - plane) ** 2) ** 0.5) for i in range(len(r)) if abs(y[i] - plane) < r[i]]
    assert expected, "the plane should cut some spheres of the small scene"
    fig, ax = plt.subplots()
    coll = draw_section(ax, x, y, z, r, plane, footprint)
    # the collection's own centres and widths (data units), as matplotlib draws them
    drawn = [(cx, cz, w / 2) for (cx, cz), w in zip(coll.get_offsets(), coll.get_widths())]
    plt.close(fig)
    assert len(drawn) == len(expected)
    np.testing.assert_allclose(sorted(drawn), sorted(expected), rtol=1e-6, atol=1e-9)
    for name in ("section.png", "plan.png", "gsd.png"):
        assert (out / "plots" / name).stat().st_size > 5000
