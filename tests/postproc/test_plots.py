from postproc.plots import across_n_plot


def test_the_across_n_figure_draws_what_has_values_and_skips_what_has_none(tmp_path):
    # a ratio with no value at any N (a bed too thin for a core box) must not stop the figure,
    # and an odd number of metrics leaves the spare panel blank rather than an empty axis
    data = {"porosity_core": {0.8: [(5000, 0.362, 0.001), (20000, 0.374, 0.0006)], 0.5: []},
            "porosity_paper_landed": {0.8: [(2000, 0.47, 0.002)], 0.5: [(5000, 0.41, 0.0)]},
            "fabric.anisotropy_horizontal": {0.8: [(1000, 0.02, 0.01)], 0.5: []}}
    png = across_n_plot(tmp_path / "across.png", data)
    assert png.exists() and png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
