"""The showcase's crop and image strip on synthetic frames (no rendering): the crop is where the
methods' errors differ, on the surface; a further per-pixel row (the place left for perceptual
error maps or masks) joins the strip without any other change."""

import numpy as np

from aliasing.report import figures as F
from aliasing.report.showcase import CROP_FRACTION, PixelMap, Showcase, StripRow, differ_most, difference_row, strip_rows


def frames(h=64, w=64, seed=0):
    """A grey reference, and three methods: equal except in one patch (rows 40-48, columns 8-24),
    where their errors differ (0, 0.1, 0.3)."""
    rng = np.random.default_rng(seed)
    ref = np.full((h, w, 3), 0.5) + rng.normal(0, 1e-4, (h, w, 1))
    out = {}
    for k, e in enumerate((0.0, 0.1, 0.3)):
        f = ref.copy()
        f[40:48, 8:24] += e
        out[f"m{k}" if k else "gl:peer"] = f
    return ref, out


def test_the_crop_is_where_methods_differ():
    ref, fr = frames()
    mask = np.ones(ref.shape[:2], bool)
    r0, r1, c0, c1 = differ_most(fr, ref, mask)
    assert (r1 - r0, c1 - c0) == (round(64 * CROP_FRACTION[0]), round(64 * CROP_FRACTION[1]))  # 8 x 16
    assert (r0, r1, c0, c1) == (40, 48, 8, 24)  # the window the patch fills exactly


def test_the_crop_stays_on_the_surface():
    ref, fr = frames()
    mask = np.ones(ref.shape[:2], bool)
    mask[:, :20] = False  # the left of the patch shows the background
    r0, r1, c0, c1 = differ_most(fr, ref, mask)
    assert mask[r0:r1, c0:c1].all() and c0 >= 20 and r0 <= 40 < r1  # the patch's covered part, as far as it goes


def showcase():
    ref, fr = frames()
    mask = np.ones(ref.shape[:2], bool)
    return Showcase({}, 64, ref, mask, fr, {}, differ_most(fr, ref, mask))


def test_strip_takes_one_more_per_pixel_row():
    show = showcase()
    assert [r.title.split("\n")[0] for r in strip_rows(show)][:2] == ["frame - reference", "FLIP error"]
    base = strip_rows(show, (difference_row,))
    d = base[0].maps["m2"].image
    assert np.allclose(d[40:48, 8:24], 0.3) and np.allclose(d[:40], 0, atol=1e-3)  # luminance of a grey step is the step

    def mask_row(s):  # e.g. an interior/edge mask, or a perceptual error map
        return StripRow("extra map", {n: PixelMap(np.ones(s.mask.shape), "gray", 0, 1) for n in s.frames}, "extra")

    one = F.image_strip(show, base)
    two = F.image_strip(show, strip_rows(show, (difference_row, mask_row)))
    images = lambda fig: sum(len(ax.images) for ax in fig.axes)  # noqa: E731
    # the second figure has one more image per method (the reference has no map in either row)
    assert images(two) - images(one) == len(show.frames)
    assert any(ax.get_ylabel() == "extra map" for ax in two.axes)
    titles = [ax.get_title() for ax in one.axes if ax.get_title()]
    assert titles[0].startswith("reference") and any(t.startswith("gl:peer\ncrop RMS error 0.000") for t in titles)


def test_an_option_sweep_shows_each_label_with_its_own_options():
    """Two entries of one filter (max_aniso 2 and 16): two showcase frames, each rendered with its
    own options, not one frame under the method's name."""
    from aliasing.report.showcase import agreement, render_showcase

    study = {"scene": {"fov_y": 60.0, "plane_size": 40.0, "repeats": 20.0}, "textures": {},
             "filters": [{"name": "aniso", "label": "aniso[max_aniso=2]", "options": {"max_aniso": 2.0}},
                         {"name": "aniso", "label": "aniso[max_aniso=16]", "options": {"max_aniso": 16.0}}]}
    scenario = {"distance": 4.0, "obliquity": 80.0, "rotation": 0.0, "texture_size": 64, "checks": 8, "resolution": 48}
    show = render_showcase(study, scenario, ["aniso[max_aniso=2]", "aniso[max_aniso=16]"], resolution=48)
    assert set(show.frames) == {"aniso[max_aniso=2]", "aniso[max_aniso=16]"} and not show.skipped
    assert np.abs(show.frames["aniso[max_aniso=2]"] - show.frames["aniso[max_aniso=16]"]).max() > 0.01
    assert show.methods["aniso[max_aniso=16]"] == "aniso"
    agreement(show)  # labels resolve to their method
