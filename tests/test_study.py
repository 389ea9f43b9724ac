"""The study harness: spec validation, cells, cache and resume, Dask, tables, regression, Pareto."""

from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from aliasing.cli import main
from aliasing.study.analysis import fit_exponent, pareto_front
from aliasing.study.runner import ResultsError, load_results, run_study
from aliasing.study.spec import StudyError, load_study, parse_study

ROOT = Path(__file__).resolve().parents[1]


def _small(**axes):
    data = {
        "axes": {"distance": [3.0], "obliquity": [0.0, 70.0], "texture_size": [64], "checks": [8], "resolution": [32], **axes},
        "filters": [{"name": "point"}, {"name": "trilinear"}, {"name": "ewa"}, {"name": "reference"}],
        "metrics": {"compute": ["aliasing_error", "blur", "rmse", "flicker"], "repeats": 1, "flicker_frames": 2},
    }
    return parse_study(data, name="small")


def _numbers(df):
    return df.drop(columns=[c for c in df.columns if c.startswith("time_") or c.startswith("env_")]).sort_values(["obliquity", "distance", "filter"]).reset_index(drop=True)


def test_study_spec_errors():
    with pytest.raises(StudyError, match=r"axes.obliqity is not a known axis \(did you mean 'obliquity'\?\)"):
        parse_study({"axes": {"obliqity": [1]}})
    with pytest.raises(StudyError, match=r"axes.obliquity must be degrees in \[0, 90\]"):
        parse_study({"axes": {"obliquity": [95]}})
    with pytest.raises(StudyError, match=r"filters\[0\].name must be one of .*did you mean 'trilinear'"):
        parse_study({"filters": [{"name": "trilinaer"}]})
    with pytest.raises(StudyError, match=r"metrics.compute names an unknown metric 'blurr'"):
        parse_study({"metrics": {"compute": ["blurr"]}})
    with pytest.raises(StudyError, match="geometric"):
        parse_study({"axes": {"distance": {"geometric": [0, 4, 3]}}})
    s = parse_study({"axes": {"distance": {"geometric": [1, 64, 7]}}})
    np.testing.assert_allclose(s.axes["distance"], [1, 2, 4, 8, 16, 32, 64])


def test_shipped_studies_parse():
    for name in ("default", "full", "ci_small"):
        s = load_study(ROOT / "studies" / f"{name}.toml")
        assert s.scenarios()
    default = load_study(ROOT / "studies" / "default.toml")
    from aliasing.methods import method_names

    assert {f.name for f in default.filters} == set(method_names(peers=False))  # covers every filter of ours
    assert max(default.axes["obliquity"]) >= 85


def test_cache_resume_and_identical_rows(tmp_path):
    study = _small()
    out = tmp_path / "r"
    first = run_study(study, out, workers=1, progress=False)
    assert len(first) == 2 * 4 and set(first["filter"]) == {"point", "trilinear", "ewa", "reference"}
    cells = sorted((out / "cells").glob("*.json"))
    assert len(cells) == 8 and (out / "results.parquet").exists()
    stamp = {p: p.stat().st_mtime_ns for p in cells}
    again = run_study(study, out, workers=1, progress=False)  # nothing to compute
    assert {p: p.stat().st_mtime_ns for p in cells} == stamp
    # an interrupted run: some cells lost; the resumed run recomputes exactly those, bit-identical
    for p in cells[::3]:
        p.unlink()
    resumed = run_study(study, out, workers=1, progress=False)
    pd.testing.assert_frame_equal(_numbers(resumed), _numbers(first), check_exact=True)
    pd.testing.assert_frame_equal(_numbers(again), _numbers(first), check_exact=True)
    # the reference row has zero error, point sampling the most at 70 degrees
    far = first[first.obliquity == 70.0].set_index("filter")
    assert far.loc["reference", "rmse"] == 0.0
    assert far.loc["point", "aliasing_error"] > far.loc["trilinear", "aliasing_error"]
    assert far.loc["point", "flicker"] > far.loc["trilinear", "flicker"]


def test_lod_is_non_decreasing_with_distance(tmp_path):
    study = _small(distance=[2.0, 4.0, 8.0, 16.0], obliquity=[60.0])
    df = run_study(study, tmp_path / "d", workers=1, progress=False)
    lod = df[df["filter"] == "trilinear"].sort_values("distance")["mean_lod"].to_numpy()
    assert np.all(np.diff(lod) >= 0) and lod[-1] > lod[0]


def test_dask_local_cluster_equals_the_local_run(tmp_path):
    from dask.distributed import LocalCluster

    study = _small()
    local = run_study(study, tmp_path / "local", workers=1, progress=False)
    with LocalCluster(n_workers=1, threads_per_worker=1, processes=False, dashboard_address=None) as cluster:
        remote = run_study(study, tmp_path / "dask", scheduler=cluster.scheduler_address, progress=False)
    pd.testing.assert_frame_equal(_numbers(remote), _numbers(local), check_exact=True)


def test_parallel_processes_equal_serial(tmp_path):
    study = _small()
    serial = run_study(study, tmp_path / "s", workers=1, progress=False)
    parallel = run_study(study, tmp_path / "p", workers=2, progress=False)
    pd.testing.assert_frame_equal(_numbers(parallel), _numbers(serial), check_exact=True)


def test_results_directory_errors(tmp_path):
    (tmp_path / "a_file").write_text("not a directory")
    with pytest.raises(ResultsError, match="not writable"):
        run_study(_small(), tmp_path / "a_file" / "r", workers=1, progress=False)
    with pytest.raises(ResultsError, match="no results table"):
        load_results(tmp_path / "missing")


def test_two_studies_cannot_write_the_same_directory(tmp_path):
    import fcntl

    out = tmp_path / "shared"
    (out / "cells").mkdir(parents=True)
    with open(out / ".lock", "w") as held:
        fcntl.flock(held, fcntl.LOCK_EX | fcntl.LOCK_NB)
        with pytest.raises(ResultsError, match="in use by another study"):
            run_study(_small(), out, workers=1, progress=False)


def test_check_names_each_metric_and_cell_that_moved(tmp_path, capsys):
    study = load_study(ROOT / "studies" / "ci_small.toml")
    out = tmp_path / "ci"
    run_study(study, out, workers=1, progress=False)
    assert main(["check", str(out), "--baseline", str(out)]) == 0
    moved = pd.read_csv(out / "results.csv")
    moved.loc[moved["filter"] == "trilinear", "rmse"] += 0.01
    moved.to_csv(tmp_path / "moved.csv", index=False)
    assert main(["check", str(out), "--baseline", str(tmp_path / "moved.csv")]) == 1
    err = capsys.readouterr().err
    moved = [line.split() for line in err.splitlines() if line.split()[:2] == ["trilinear", "rmse"] and line.split()[-1] == "better"]
    assert sorted(m[2] for m in moved) == ["obliquity=0", "obliquity=75"], err


def test_ci_small_study_holds_the_committed_baseline(tmp_path):
    """The regression guard: studies/ci_small.toml against studies/baselines/ci_small.csv
    (written by `aliasing study studies/ci_small.toml` and committed; rewritten when the metrics moved
    to the interior pixel set, again when the reference became exact at the plane's far edge,
    where partly covered pixels now mix in the background, and when ewa's weights came from a table:
    its rows moved, ssim by at most 1.4e-7, rmse 2.5e-8, psnr 1.3e-6, blur 6.3e-8; two other values
    by <= 1e-12, the metrics' own rounding; and when blur became the band-limited measure, the old
    values kept exactly as blur_magnified: CHANGELOG.md)."""
    out = tmp_path / "ci"
    assert main(["study", str(ROOT / "studies" / "ci_small.toml"), "-o", str(out), "--workers", "1", "-q"]) == 0
    assert main(["check", str(out), "--baseline", str(ROOT / "studies" / "baselines" / "ci_small.csv")]) == 0


def test_pareto_front_and_exponent():
    err = np.array([0.5, 0.1, 0.3, 0.1, 0.05])
    t = np.array([1.0, 2.0, 1.5, 3.0, 10.0])
    assert pareto_front(err, t).tolist() == [0, 2, 1, 4]
    x = np.array([128, 256, 512, 1024])
    assert fit_exponent(x, 3e-7 * x**2.0) == pytest.approx(2.0)


def test_distortion_study_affine_error_grows_with_obliquity_and_falls_with_refinement(tmp_path):
    """Screen-space (affine) interpolation distorts the texture, and mesh refinement shrinks the distortion."""
    study = parse_study({"axes": {"distance": [6.0], "obliquity": [0.0, 45.0, 75.0], "texture_size": [64], "checks": [8],
                                  "resolution": [48], "subdivisions": [1, 4, 16], "interpolation": ["perspective", "affine"]},
                         "scene": {"plane_size": 8.0, "repeats": 4.0},
                         "filters": [{"name": "trilinear"}], "metrics": {"compute": ["uv_error", "rmse"], "repeats": 1}})
    df = run_study(study, tmp_path / "dist", workers=1, progress=False)
    aff = df[df["interpolation"] == "affine"].pivot_table(index="obliquity", columns="subdivisions", values="uv_error")
    assert np.all(df[df["interpolation"] == "perspective"]["uv_error"] == 0.0)
    assert np.allclose(aff.loc[0.0], 0.0, atol=1e-9)  # constant depth: affine is exact
    assert np.all(np.diff(aff.loc[75.0].to_numpy()) < 0)  # refinement helps
    assert aff.loc[75.0, 1] > aff.loc[45.0, 1] > 1.0  # more obliquity, more distortion (texels)
    assert aff.loc[75.0, 16] < aff.loc[75.0, 1] / 50  # error ~ 1 / subdivisions^2
    load_study(ROOT / "studies" / "distortion_affine.toml")


def test_peer_methods_parse_to_their_canonical_names_and_keep_the_study_name():
    s = parse_study({"filters": ["trilinear", {"name": "gl:aniso16"}, {"name": "oiio:aniso-bilinear", "label": "oiio aniso"},
                                 "mitsuba:spp64"]}, name="mine")
    assert s.name == "mine"  # (a method variable once shadowed it)
    assert [f.name for f in s.filters] == ["trilinear", "gl:aniso16", "oiio:aniso", "mitsuba:spp64"]
    with pytest.raises(StudyError, match=r"filters\[0\].options: .*gl:trilinear cannot honour the option.*max_aniso"):
        parse_study({"filters": [{"name": "gl:trilinear", "options": {"max_aniso": 4}}]})
    with pytest.raises(StudyError, match=r"filters\[0\].name is invalid: .*\[1, 4096\]"):
        parse_study({"filters": ["mitsuba:spp0"]})


def test_a_study_file_cannot_choose_its_results_folder():
    from aliasing.errors import StudyError
    from aliasing.study.spec import parse_study

    with pytest.raises(StudyError, match=r"output is not a study key.*aliasing study FILE -o DIR"):
        parse_study({"output": "results/elsewhere", "filters": [{"name": "bilinear"}]})
