"""Procedural and proxy texture coordinates: closed forms, seams, proxies, mesh files."""

import math
from pathlib import Path

import numpy as np
import pytest

from aliasing.filters import FilterOptions
from aliasing.filters.lod import lod
from aliasing.geometry import Mesh, mappings
from aliasing.raster import rasterize
from aliasing.render import render
from aliasing.scene import load_scene, parse_scene

ROOT = Path(__file__).resolve().parents[1]


def test_cylinder_coordinates_match_the_closed_form():
    m = mappings.cylinder(n_around=12, n_height=3, radius=1.5, height=2.0)
    # u in [0, 1] -> phi in [0, 2 pi], v in [0, 1] -> y in [0, h] (v = 0 at the top)
    phi = m.uv[:, 0] * 2 * math.pi
    np.testing.assert_allclose(m.positions[:, 0], 1.5 * np.cos(phi), atol=1e-12)
    np.testing.assert_allclose(m.positions[:, 2], 1.5 * np.sin(phi), atol=1e-12)
    np.testing.assert_allclose(m.positions[:, 1], 2.0 * (1 - m.uv[:, 1]), atol=1e-12)
    # the function form agrees at every vertex off the seam (where u is 0 and 1 on the two copies)
    off = (m.uv[:, 0] > 0) & (m.uv[:, 0] < 1)
    np.testing.assert_allclose(mappings.cylinder_uv(m.positions[off], 2.0), m.uv[off], atol=1e-12)
    # sides only: no vertex at y strictly inside a cap
    assert np.allclose(np.hypot(m.positions[:, 0], m.positions[:, 2]), 1.5)


def test_no_triangle_straddles_a_seam():
    for m in (mappings.cylinder(16, 2), mappings.sphere(16, 8)):
        du = np.ptp(m.uv[m.triangles][:, :, 0], axis=1)
        assert du.max() <= 1 / 16 + 1e-12


def test_cube_seamless_edges_are_continuous_and_cut_edges_are_reported():
    edges = mappings.cube_edges()
    assert len(edges) == 12
    seamless = {k for k, v in edges.items() if v}
    # the unwrapped cross keeps exactly its 5 internal adjacencies
    assert seamless == {("+y", "+z"), ("-x", "+z"), ("+z", "+x"), ("+z", "-y"), ("+x", "-z")}
    m = mappings.cube(n=4)
    # on a seamless edge, coincident vertices of the two faces carry the same uv; on a cut edge not
    pos = np.round(m.positions, 12)
    faces = np.repeat(list(mappings.CUBE_FACES), 25)
    for (a, b), cont in edges.items():
        ia, ib = np.nonzero(faces == a)[0], np.nonzero(faces == b)[0]
        shared = [(i, j) for i in ia for j in ib if np.array_equal(pos[i], pos[j])]
        assert len(shared) == 5
        same = [np.allclose(m.uv[i], m.uv[j]) for i, j in shared]
        assert all(same) if cont else not all(same)


@pytest.mark.parametrize("proxy, mesh", [("cylinder", mappings.cylinder(24, 4, 1.0, 2.0)), ("sphere", mappings.sphere(24, 12, 1.0)),
                                         ("cube", mappings.cube(4, 2.0))])
@pytest.mark.parametrize("method", mappings.PROXY_METHODS)
def test_each_proxy_method_is_the_identity_when_the_target_is_the_proxy(proxy, mesh, method):
    out = mappings.proxy_uv(mesh, proxy, method, radius=1.0, height=2.0)
    # corner by corner (the seams' duplicated vertices come after the target's), as points on the
    # texture's torus (u = 0 and u = 1 are the same seam), away from the poles and cube edges where
    # several faces/columns meet at one position
    np.testing.assert_array_equal(out.positions[out.triangles], mesh.positions[mesh.triangles])
    got = out.uv[out.triangles].reshape(-1, 2)
    p = mesh.positions[mesh.triangles].reshape(-1, 3)
    if proxy == "sphere":
        keep = np.abs(p[:, 1]) < 0.999
    elif proxy == "cube":
        keep = (np.sort(np.abs(p), axis=1)[:, 1] < 0.999)
    else:
        keep = np.ones(len(p), bool)
    if method == "target_normal" and proxy == "cube":
        keep &= np.sort(np.abs(p), axis=1)[:, 1] < 0.75  # vertex normals bend near the edges
    d = np.abs(got[keep] - mesh.uv[mesh.triangles].reshape(-1, 2)[keep])
    d[:, 0] = np.minimum(d[:, 0], 1 - d[:, 0])
    assert d.max() < 1e-9


def _welded(mesh):
    """``mesh`` with coincident vertices merged (what a mesh file made elsewhere looks like: no
    duplicated seam vertices)."""
    _, first, inverse = np.unique(np.round(mesh.positions, 9), axis=0, return_index=True, return_inverse=True)
    return Mesh(mesh.positions[first], np.zeros((len(first), 2)), inverse.reshape(-1)[mesh.triangles])


@pytest.mark.parametrize("proxy, mesh, du, dv", [("cylinder", mappings.cylinder(16, 2, 1.0, 2.0), 1 / 16, 1 / 2),
                                                 ("sphere", mappings.sphere(16, 8, 1.0), 1 / 16, 1 / 8),
                                                 ("cube", mappings.cube(3, 2.0), 1 / 12, 1 / 9)])
@pytest.mark.parametrize("method", mappings.PROXY_METHODS)
def test_proxy_coordinates_cut_the_seams_of_a_welded_mesh(proxy, mesh, du, dv, method):
    """A target without seam vertices (welded) gets them: every triangle spans at most its own
    cell of the procedural grid (1/n_around of u; for the cube 1/(4 n) x 1/(3 n) of the cross),
    where without the cut the triangles across the seam span almost all of u (or two cells of the
    cross); the corners keep their positions."""
    target = _welded(mesh)
    assert len(target.positions) < len(mesh.positions)
    out = mappings.proxy_uv(target, proxy, method, radius=1.0, height=2.0)
    np.testing.assert_array_equal(out.positions[out.triangles], target.positions[target.triangles])
    corners = out.uv[out.triangles]
    assert np.ptp(corners[:, :, 0], axis=1).max() <= du + 1e-9  # 1e-9: rounding of atan2 and the face projection
    assert np.ptp(corners[:, :, 1], axis=1).max() <= dv + 1e-9


def test_rays_from_the_centre_of_a_sphere_equal_the_sphere_mapping():
    rng = np.random.default_rng(3)
    target = Mesh(rng.normal(size=(200, 3)) * rng.uniform(0.2, 3.0, (200, 1)), np.zeros((200, 2)), [[0, 1, 2]])
    got = mappings.proxy_uv(target, "sphere", "centre").uv[:200]  # the target's vertices (seam copies follow)
    np.testing.assert_allclose(got, mappings.sphere_uv(target.positions), atol=1e-12)


def test_lod_along_the_cylinder_seam_equals_the_lod_beside_it():
    scene = load_scene(ROOT / "studies" / "cylinder.toml")
    f = rasterize([o.mesh for o in scene.objects], scene.camera)
    u = f.uv[..., 0]
    lam = np.full(f.shape, np.nan)
    lam[f.mask] = lod(f.texel_jacobian(512, 512), FilterOptions(min_lod=-20))
    rows = np.nonzero(f.mask.any(axis=1))[0][5:-5]
    seam_cols = []
    for r in rows:
        c = np.nonzero(f.mask[r, :-1] & f.mask[r, 1:] & (np.abs(u[r, 1:] - u[r, :-1]) > 0.5))[0]
        if len(c):
            seam_cols.append((r, c[0]))
    assert len(seam_cols) > 100, "the seam must face the camera in the example"
    for r, c in seam_cols:
        beside = lam[r, [c - 2, c + 3]]
        assert np.all(np.abs(lam[r, [c, c + 1]] - beside.mean()) < 0.05)


@pytest.mark.parametrize("ext", [".obj", ".ply", ".stl"])
def test_meshes_load_from_files_and_take_proxy_coordinates(tmp_path, ext):
    import meshio

    sph = mappings.sphere(16, 8, 1.0)
    path = tmp_path / f"s{ext}"
    meshio.write(str(path), meshio.Mesh(sph.positions, [("triangle", sph.triangles)]))
    scene = parse_scene({"camera": {"position": [0, 0, 4], "target": [0, 0, 0], "resolution": [32, 32]},
                         "objects": [{"type": "file", "path": str(path), "proxy": "sphere", "method": "centre"}]}, base=tmp_path)
    mesh = scene.objects[0].mesh
    assert mesh.n_triangles == sph.n_triangles
    n = len(meshio.read(str(path)).points)  # the file's vertices first (STL merges them), then the seam's copies
    np.testing.assert_allclose(mesh.uv[:n], mappings.sphere_uv(mesh.positions[:n]), atol=1e-6)
    assert np.ptp(mesh.uv[mesh.triangles][:, :, 0], axis=1).max() <= 1 / 16 + 1e-6
    frame = render(scene)
    assert frame.mask.sum() > 100 and np.all(np.isfinite(frame.image))


def test_bad_mapping_input():
    from aliasing.errors import GeometryError, SceneError

    with pytest.raises(GeometryError, match="proxy must be one of"):
        mappings.proxy_uv(mappings.cube(1), "cone", "centre")
    with pytest.raises(SceneError, match=r"objects\[0\].proxy must be one of .*did you mean 'sphere'"):
        parse_scene({"objects": [{"type": "mesh", "positions": [[0, 0, 1], [1, 0, 1], [0, 1, 1]], "triangles": [[0, 1, 2]], "proxy": "spere"}]})
    with pytest.raises(SceneError, match="cannot read mesh file"):
        parse_scene({"objects": [{"type": "file", "path": "/nonexistent.obj"}]})


def test_mapping_statistics_rank_the_stretch_and_the_filters():
    """The cylinder wraps a square texture around 2 pi r = 6.28 by h = 2: texels are pi times
    wider than tall, so its median anisotropy exceeds the sphere's and the cube's; the filters
    that follow anisotropy (aniso) beat trilinear on every mapping."""
    from aliasing.distortion import mapping_statistics

    df = mapping_statistics(filters=("trilinear", "aniso"), resolution=96).set_index(["shape", "filter"])
    med = df["anisotropy_median"].groupby("shape").first()
    assert med["cylinder"] > med["sphere"] and med["cylinder"] > med["cube"] and med.min() >= 1.0
    # aliasing_error is NaN (nothing to measure) exactly where no pixel is under-sampled
    assert np.isfinite(df.drop(columns=["aliasing_error"]).to_numpy(dtype=float)).all()
    assert (np.isnan(df["aliasing_error"]) == (df["undersampled_px"] == 0)).all()
    for shape in ("cylinder", "cube", "sphere"):
        assert df.loc[(shape, "aniso"), "rmse"] < df.loc[(shape, "trilinear"), "rmse"]


def test_mappings_cli(capsys):
    from aliasing.cli import main

    assert main(["mappings", str(ROOT / "studies" / "mappings.toml")]) == 0
    out = capsys.readouterr().out
    assert "cylinder" in out and "anisotropy_median" in out
