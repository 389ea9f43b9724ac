"""Fuzzing `aliasing score`'s frames (issue 36, item 6): hypothesis hands `score_frame` arrays of
any shape (2-D, 3-D with 1..5 channels, wrong sizes, transposed, 1-D, 4-D), dtype (unsigned,
signed, float16/32/64, bool, complex, object) and values (NaN, inf, huge, negative, 0..255, our
own frame scaled, flipped or shifted) for a small scene. Either a Score whose every metric is
finite or NaN with a note saying why, or one AliasingError line; never another exception. The
right frame (our bilinear render) is scored and aligned."""

from __future__ import annotations

import functools
import math
import tomllib
import warnings
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from aliasing.errors import AliasingError
from aliasing.interchange import Score, score_frame
from aliasing.render import render
from aliasing.scene import parse_scene

FAST = dict(deadline=None, suppress_health_check=[HealthCheck.too_slow])
STUDY = Path(__file__).resolve().parents[1] / "studies" / "oblique_plane.toml"
W, H = 24, 20  # not square: a transposed frame is another shape
DTYPES = [np.uint8, np.uint16, np.int32, np.int64, np.float16, np.float32, np.float64, np.bool_, np.complex128, object]
VALUES = [math.nan, math.inf, -math.inf, 1e300, -1e300, 1e39, -1.0, 0.0, 255.0, 0.5, 65535.0]


@functools.lru_cache(maxsize=1)
def scene_and_frame():
    data = tomllib.loads(STUDY.read_text())
    data["camera"]["resolution"] = [W, H]
    data["textures"]["checker"]["size"] = 64
    scene = parse_scene(data, source=str(STUDY), base=STUDY.parent)
    return scene, render(scene, filter_name="bilinear").image


@st.composite
def frames(draw):
    """(a frame, how it was made): our frame altered, or an array of a drawn shape and dtype."""
    _, ours = scene_and_frame()
    rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
    source = draw(st.sampled_from(["ours", "ours", "random", "constant", "codes"]))
    shape = draw(st.sampled_from([(H, W), (H, W, 1), (H, W, 2), (H, W, 3), (H, W, 3), (H, W, 4), (H, W, 5), (W, H, 3), (W, H),
                                  (H + 1, W, 3), (H, W - 1), (1, 1, 3), (0, 0, 3), (H * W * 3,), (1, H, W, 3), (H, W, 0)]))
    if source == "ours":
        a = ours
        if len(shape) >= 2 and shape[:2] == (W, H):
            a = np.transpose(a, (1, 0, 2))
        alter = draw(st.sampled_from(["as is", "as is", "x255", "flip rows", "flip columns", "roll", "negate", "poke"]))
        a = {"as is": lambda a: a, "x255": lambda a: a * 255, "flip rows": lambda a: a[::-1], "flip columns": lambda a: a[:, ::-1],
             "roll": lambda a: np.roll(a, 1, axis=1), "negate": lambda a: -a, "poke": lambda a: a}[alter](a).copy()
        if alter == "poke":  # one pixel set to a drawn value
            a[draw(st.integers(0, a.shape[0] - 1)), draw(st.integers(0, a.shape[1] - 1))] = draw(st.sampled_from(VALUES))
        channels = draw(st.sampled_from([None, 1, 3, 4]))
        if channels == 1:
            a = a[:, :, 0]
        elif channels == 4:
            a = np.concatenate([a, np.ones(a.shape[:2] + (1,))], axis=2)
        how = f"ours ({alter}, {channels or 3} channels)"
    elif source == "random":
        a = rng.uniform(draw(st.sampled_from([-1.0, 0.0])), draw(st.sampled_from([1.0, 255.0, 1e30])), shape)
        how = f"random {shape}"
    elif source == "constant":
        a = np.full(shape, draw(st.sampled_from(VALUES)))
        how = f"constant {shape}"
    else:
        a = rng.integers(0, 256, shape).astype(np.float64)
        how = f"8-bit codes {shape}"
    dtype = draw(st.sampled_from([np.float64, np.float64, np.float32] + DTYPES))
    with warnings.catch_warnings(), np.errstate(all="ignore"):
        warnings.simplefilter("ignore")  # NaN or inf cast to integers: whatever numpy makes of them
        a = a.astype(dtype)
    return a, f"{how} as {np.dtype(dtype)}"


def check_score_or_one_line(scene, frame, check=True):
    """The property: a Score with finite (or noted-NaN) metrics, or one AliasingError line."""
    try:
        score = score_frame(scene, frame, check=check)
    except AliasingError as e:
        msg = str(e)
        assert msg and "\n" not in msg and "\r" not in msg, msg
        return None
    assert isinstance(score, Score)
    for name, value in score.metrics.items():
        assert isinstance(value, float)
        assert math.isfinite(value) or (math.isnan(value) and score.notes.get(name)), (name, value, score.notes)
    # only a numeric frame of the camera's size, every pixel finite, is ever scored
    a = np.asarray(frame)
    assert a.dtype.kind in "uif" and a.shape[:2] == (H, W) and a.ndim in (2, 3), (a.dtype, a.shape)
    assert np.all(np.isfinite(a.astype(np.float64))), "scored a frame holding NaN or inf"
    return score


@settings(max_examples=150, **FAST)
@given(made=frames(), check=st.sampled_from([True, True, False]))
def test_any_frame_is_scored_with_finite_metrics_or_refused_in_one_line(made, check):
    scene, _ = scene_and_frame()
    frame, how = made
    score = check_score_or_one_line(scene, frame, check)
    if score is not None and check:
        assert score.alignment.verdict == "aligned", (how, score.alignment.message)


@pytest.mark.parametrize("dtype", [np.float64, np.float32, np.float16])
@pytest.mark.parametrize("channels", [3, 4, 1])
def test_the_right_frame_is_scored_and_aligned(dtype, channels):
    scene, ours = scene_and_frame()
    frame = ours if channels == 3 else ours[:, :, 0] if channels == 1 else np.concatenate([ours, np.ones((H, W, 1))], axis=2)
    score = check_score_or_one_line(scene, frame.astype(dtype))
    assert score is not None, "our own bilinear frame was refused"
    assert score.alignment.verdict == "aligned", score.alignment.message
    assert score.pixels["pixels"] > 0
    if dtype is np.float64 and channels == 3:
        assert score.alignment.errors["aligned"] == 0.0


@pytest.mark.parametrize("value", [1e154, 1e300, -1e300])
@pytest.mark.parametrize("kind", ["constant", "ours scaled"])
def test_huge_finite_frames_are_refused_even_without_the_check(value, kind):
    """Finite pixels past MAX_COLOUR would overflow every metric's squares (inf, NaN, no note)."""
    from aliasing.errors import AlignmentError

    scene, ours = scene_and_frame()
    frame = np.full((H, W, 3), value) if kind == "constant" else ours * value
    with pytest.raises(AlignmentError, match="beyond"):
        score_frame(scene, frame, check=False)
