"""Geometry, STL I/O, bad input and hydrostatics of the flap (no BEM sweep: fast)."""


import numpy as np
import pytest

from oswec_ros.config import REPO_ROOT, ConfigError, load_device
from oswec_ros.hydro.geometry import (GeometryError, StlError, build_geometry, check_device_geometry,
                                      mesh_triangles, read_stl, refine_triangles, write_stl)

DEVICE = REPO_ROOT / "config" / "devices" / "wecsim_oswec.yaml"
DATA = REPO_ROOT.parent / "shared" / "data" / "wecsim_oswec"
needs_data = pytest.mark.skipif(not (DATA / "flap.stl").is_file(),
                                reason=f"reference data folder {DATA} absent (shared/data/wecsim_oswec)")


@pytest.fixture(scope="module")
def device():
    return load_device(DEVICE)


def with_(dev, part=None, **kw):
    if part is None:
        return dev.model_copy(update=kw)
    return dev.model_copy(update={part: getattr(dev, part).model_copy(update=kw)})


def closed_surface_volume(tris):
    """Divergence theorem: V = 1/6 sum (v0 . (v1 x v2)) for an outward-oriented closed surface."""
    return float(np.sum(np.einsum("ij,ij->i", tris[:, 0], np.cross(tris[:, 1], tris[:, 2]))) / 6)


def tri_area(tris):
    return float(0.5 * np.linalg.norm(np.cross(tris[:, 1] - tris[:, 0], tris[:, 2] - tris[:, 0]), axis=1).sum())


# ---------------------------------------------------------------- meshing
def test_box_panels_symmetry_and_lid(device):
    dev = with_(device, "hydro", panel_size=1.0)
    g = build_geometry(dev)
    assert g.symmetric
    # flap resting on the base, z = -9.4 .. 0: x 2, y 18, z 10 panels of ~1 m; front/back 2*18*10,
    # ends 2*2*10, no bottom (it lies on the base top)
    assert g.flap_bottom_z == pytest.approx(-9.4)
    assert g.flap.nb_faces == 2 * 18 * 10 + 2 * 2 * 10
    # base 1.8 x 18.04 x 1.5 without its bottom (on the seabed) nor the top under the flap:
    # x 2, y 20 (19 rounded up to even), z 2; + the 2 cm strips of top beyond the flap ends
    assert g.base.nb_faces == 2 * 20 * 2 + 2 * 2 * 2 + 4
    hull, mask = g.hull()
    assert type(hull).__name__ == "ReflectionSymmetricMesh"  # both symmetries survive the join
    assert type(hull.half).__name__ == "ReflectionSymmetricMesh"
    assert mask.sum() == g.flap.nb_faces and hull.nb_faces == g.nb_panels
    # wetted flap: from its bottom to still water, no face above z = 0
    fv = g.flap.merged().vertices
    assert fv[:, 2].min() == pytest.approx(-9.4) and fv[:, 2].max() == pytest.approx(0.0)
    # the lid covers the whole waterplane 1.8 x 18 m at z = 0, normals down
    lid = g.lid.merged()
    assert np.allclose(lid.vertices[:, 2], 0.0)
    assert lid.faces_areas.sum() == pytest.approx(dev.flap.thickness * dev.flap.width)
    assert np.all(lid.faces_normals[:, 2] < -0.99)


def _horizontal_area(mesh, z, sign):
    m = mesh.merged() if hasattr(mesh, "merged") else mesh
    on = np.isclose(m.faces_centers[:, 2], z) & (np.sign(m.faces_normals[:, 2]) == sign)
    return float(m.faces_areas[on].sum())


@pytest.mark.parametrize("flap_width, base_width", [(18.0, 18.04), (24.0, 18.0), (16.0, 18.0)])
@pytest.mark.parametrize("symmetry", [True, False])
def test_flap_resting_on_base_leaves_only_the_uncovered_faces(device, flap_width, base_width, symmetry):
    """No water between a flap and the base it rests on: the flap bottom stays only where it
    overhangs the base, the base top only beyond the flap (areas in closed form)."""
    dev = with_(with_(with_(device, "flap", width=flap_width), "base", width=base_width),
                "hydro", panel_size=1.0, symmetry=symmetry)
    g = build_geometry(dev)
    t, zb = dev.flap.thickness, -9.4
    assert _horizontal_area(g.flap, zb, -1) == pytest.approx(t * max(flap_width - base_width, 0.0))
    assert _horizontal_area(g.base, zb, +1) == pytest.approx(t * max(base_width - flap_width, 0.0))
    assert g.symmetric == symmetry


def test_base_gap_opens_water_under_the_flap(device):
    dev = with_(with_(device, "flap", base_gap=0.3), "hydro", panel_size=1.0)
    g = build_geometry(dev)
    assert g.flap_bottom_z == pytest.approx(-9.1)
    assert _horizontal_area(g.flap, -9.1, -1) == pytest.approx(1.8 * 18.0)    # flap bottom wetted
    assert _horizontal_area(g.base, -9.4, +1) == pytest.approx(1.8 * 18.04)   # base top wetted
    # without a base the flap starts at its hinge
    alone = build_geometry(with_(with_(device, "base", present=False), "hydro", panel_size=1.0))
    assert alone.flap_bottom_z == pytest.approx(dev.hinge_z) and alone.base is None


def test_shipped_device_is_the_validated_geometry(device):
    """config/devices/wecsim_oswec.yaml must describe the geometry WAMIT's oswec.1 was computed
    for (the validation compares the shipped file's database with it)."""
    from oswec_ros.hydro.validate import WECSIM_GEOMETRY, device_geometry

    shipped = device_geometry(device)
    assert shipped.keys() == WECSIM_GEOMETRY.keys()
    for key, value in WECSIM_GEOMETRY.items():
        assert shipped[key] == pytest.approx(value), key


@needs_data
def test_validated_geometry_is_wecsims_stl():
    """The figures of WECSIM_GEOMETRY against WEC-Sim's own STL files (placed at their body origins)."""
    from oswec_ros.hydro.validate import WECSIM_GEOMETRY as G

    flap = read_stl(DATA / "flap.stl") + [0.0, 0.0, G["cog_z"]]
    base = read_stl(DATA / "base.stl") + [0.0, 0.0, -G["water_depth"]]
    lo, hi = flap.reshape(-1, 3).min(axis=0), flap.reshape(-1, 3).max(axis=0)
    assert hi - lo == pytest.approx([G["flap_thickness"], G["flap_width"], G["flap_top_z"] - G["flap_bottom_z"]], abs=1e-3)
    assert (lo[2], hi[2]) == pytest.approx((G["flap_bottom_z"], G["flap_top_z"]), abs=1e-3)
    lo, hi = base.reshape(-1, 3).min(axis=0), base.reshape(-1, 3).max(axis=0)
    assert hi - lo == pytest.approx(G["base"], abs=1e-3)
    assert hi[2] == pytest.approx(G["flap_bottom_z"], abs=1e-3)  # the flap rests on the base top


def test_panel_size_sets_resolution(device):
    n = [build_geometry(with_(device, "hydro", panel_size=ps)).nb_panels for ps in (1.0, 0.5)]
    assert 3.5 < n[1] / n[0] < 4.5  # half the panel edge -> ~4x the panels


# ------------------------------------------------------------------- STL
def test_stl_export_is_triangulated_and_closed(device, tmp_path):
    g = build_geometry(with_(device, "hydro", panel_size=1.0))
    paths = g.export_stl(tmp_path)
    flap = read_stl(paths["flap"])
    base = read_stl(paths["base"])
    t, w, h = device.flap.thickness, device.flap.width, device.flap.freeboard + 9.4  # bottom on the base
    # closed forms of the boxes (independent of the mesh)
    assert closed_surface_volume(flap) == pytest.approx(t * w * h, rel=1e-9)
    assert tri_area(flap) == pytest.approx(2 * (t * w + t * h + w * h), rel=1e-9)
    b = device.base
    assert closed_surface_volume(base) == pytest.approx(b.length * b.width * b.height, rel=1e-9)
    assert "facet normal" in paths["flap"].read_text()[:200]


def test_write_read_binary_and_ascii_roundtrip(tmp_path):
    tris = np.array([[[0, 0, 0], [1, 0, 0], [0, 1, 0]], [[0, 0, 0], [0, 1, 0], [0, 0, 1]],
                     [[0, 0, 0], [0, 0, 1], [1, 0, 0]], [[1, 0, 0], [0, 0, 1], [0, 1, 0]]], float)
    p = write_stl(tmp_path / "t.stl", tris)
    assert np.allclose(read_stl(p), tris)
    # binary: 80-byte header, count, 50 bytes per triangle
    import struct

    raw = b"x" * 80 + struct.pack("<I", len(tris)) + b"".join(
        struct.pack("<12fH", *([0.0] * 3), *t.ravel().tolist(), 0) for t in tris)
    (tmp_path / "b.stl").write_bytes(raw)
    assert np.allclose(read_stl(tmp_path / "b.stl"), tris)


def test_refine_keeps_area_and_bounds_edges():
    tris = np.array([[[0, 0, 0], [18, 0, 0], [0, 1.5, 0]]], float)
    fine = refine_triangles(tris, 0.6)
    edges = np.linalg.norm(np.roll(fine, -1, axis=1) - fine, axis=2)
    assert edges.max() <= 0.6 + 1e-9
    assert tri_area(fine) == pytest.approx(tri_area(tris))


def test_missing_and_broken_stl_named(device, tmp_path):
    with pytest.raises(StlError, match=r"flap\.stl: STL file .* does not exist"):
        build_geometry(with_(device, "flap", stl=tmp_path / "nope.stl"))
    (tmp_path / "empty.stl").write_bytes(b"")
    with pytest.raises(StlError, match="flap.stl: .* is empty"):
        build_geometry(with_(device, "flap", stl=tmp_path / "empty.stl"))
    (tmp_path / "trunc.stl").write_text("solid x\n facet normal 0 0 1\n  outer loop\n   vertex 0 0 0\n   vertex 1 0 0\n")
    with pytest.raises(StlError, match="not a whole number of triangles"):
        build_geometry(with_(device, "flap", stl=tmp_path / "trunc.stl"))
    (tmp_path / "junk.stl").write_bytes(bytes(range(256)) * 3)
    with pytest.raises(StlError, match="base.stl: .*neither a valid binary STL"):
        build_geometry(with_(device, "base", stl=tmp_path / "junk.stl"))
    (tmp_path / "text.stl").write_text("hello\n")
    with pytest.raises(StlError, match="no 'solid' header"):
        read_stl(tmp_path / "text.stl")


def test_stl_wrongly_placed_is_rejected(device, tmp_path):
    # a unit cube far below the surface cannot be the flap
    cube = build_geometry(with_(device, "hydro", panel_size=1.0)).export_stl(tmp_path)["base"]
    with pytest.raises(StlError, match="flap.stl"):
        build_geometry(with_(device, "flap", stl=cube))


@needs_data
def test_wecsim_stl_import_matches_wamit_volume(device):
    """WEC-Sim's flap.stl/base.stl placed with its body origins; the wetted volume
    and waterplane against WAMIT's oswec.mmx / oswec.hst (independent reference)."""
    from oswec_ros.hydro.bem import hydrostatics

    dev = with_(with_(device, "flap", stl=DATA / "flap.stl"), "base", stl=DATA / "base.stl")
    dev = with_(dev, "hydro", panel_size=1.5)
    g = build_geometry(dev)
    assert not g.symmetric
    fv = g.flap_full.vertices
    assert fv[:, 2].min() == pytest.approx(-9.4, abs=1e-6) and fv[:, 2].max() == pytest.approx(2.1, abs=1e-6)
    bv = g.base.vertices
    assert bv[:, 2].min() == pytest.approx(-10.9, abs=1e-6) and bv[:, 2].max() == pytest.approx(-9.4, abs=1e-6)
    # no base face left on the seabed, no flap face left on the base top under the flap
    assert not np.any(np.isclose(g.base.faces_centers[:, 2], -10.9))
    assert not np.any(np.isclose(g.flap.faces_centers[:, 2], -9.4) & (g.flap.faces_normals[:, 2] < -0.9))
    hst = hydrostatics(dev, g)
    # oswec.mmx VOLX 297.38 m^3, Zb -0.691 m: WAMIT meshed the rounded bottom finer than the
    # STL's facets (which lose ~2 % of volume near the bottom, raising the centre of buoyancy
    # by 0.1 m), hence 3 % and 0.15 m; a misplaced STL is off by metres
    assert hst["disp_vol"] == pytest.approx(297.38, rel=0.03)
    assert hst["cb"][2] - dev.mass.cog_z == pytest.approx(-0.691477, abs=0.15)  # STL: -0.59 m
    c33_wamit = 32.40002 * dev.hydro.rho * dev.hydro.g  # oswec.hst C(3,3)/(rho g)
    assert hst["C6"][2, 2] == pytest.approx(c33_wamit, rel=2e-3)


# -------------------------------------------------------------- bad input
def test_bad_geometry_names_the_field(device):
    cases = [
        (with_(device, "flap", freeboard=-0.5), "flap.freeboard"),          # top below the surface
        (with_(device, "flap", hinge_height=12.0), "flap.hinge_height"),    # hinge above the surface
        (with_(device, "base", height=2.5), "base.height"),                 # base taller than the hinge
        (with_(device, "flap", width=0.0), "flap.width"),
        (with_(device, "flap", thickness=-1.8), "flap.thickness"),
        (with_(device, "hydro", panel_size=5.0), "hydro.panel_size"),
        (with_(device, "mass", cog_z=3.0), "mass.cog_z"),
        (with_(device, "flap", base_gap=-0.2), "flap.base_gap"),
        (with_(device, "flap", base_gap=6.0), "flap.base_gap"),                 # bottom above the cog
        (with_(with_(device, "flap", base_gap=0.2), "base", present=False), "flap.base_gap"),
    ]
    for dev, name in cases:
        with pytest.raises(GeometryError, match=name.replace(".", r"\.")):
            check_device_geometry(dev)


def test_bad_device_yaml_names_the_key(tmp_path):
    text = DEVICE.read_text()
    bad = tmp_path / "bad.yaml"
    bad.write_text(text.replace("thickness: 1.8", "thickness: -1.8"))
    with pytest.raises(ConfigError, match=r"flap\.thickness"):
        load_device(bad)
    bad.write_text(text.replace("hinge_height: 2.0", "hinge_height: 11.0"))
    with pytest.raises(ConfigError, match=r"hinge_height"):
        load_device(bad)


# ----------------------------------------------------------- hydrostatics
def test_box_restoring_closed_form(device):
    """Net pitch restoring about the hinge vs rho g (w t^3/12 + t w h^2/2) - m g (z_G - z_h)."""
    from oswec_ros.hydro.validate import box_restoring

    r = box_restoring(device)
    assert r["C_h"] == pytest.approx(r["C_h_closed_form"], rel=1e-9)
    assert r["C33"] == pytest.approx(r["C33_closed_form"], rel=1e-9)
    # the flap resting on the base (z = -9.4 m): 12.63e6 - 6.23e6 = 6.40e6 N m/rad
    assert r["C_h"] == pytest.approx(6.405e6, rel=1e-3)


@needs_data
def test_box_restoring_matches_wamit_hst(device):
    """Net pitch restoring about the hinge vs WAMIT's oswec.hst (C55 about the centre of gravity,
    moved to the hinge with its displaced volume from oswec.mmx): the box lacks the 0.9 m fillet
    of WEC-Sim's rounded bottom (2 % of the volume, near the hinge), hence 0.5 %."""
    from oswec_ros.hydro.validate import box_restoring

    rho, g, lever = device.hydro.rho, device.hydro.g, device.mass.cog_z - device.hinge_z
    c55 = next(float(v) for i, j, v in (line.split() for line in (DATA / "oswec.hst").read_text().splitlines()[1:])
               if (i, j) == ("5", "5"))  # C(5,5)/(rho g) of the flap about its origin [m^4]
    volume = float((DATA / "oswec.mmx").read_text().split("VOLX,VOLY,VOLZ):")[1].split()[0])  # body 1 [m^3]
    wamit = rho * g * (c55 + volume * lever) - device.mass.mass * g * lever
    assert box_restoring(device)["C_h"] == pytest.approx(wamit, rel=5e-3)


def test_triangulation_preserves_area(device):
    g = build_geometry(with_(device, "hydro", panel_size=1.0))
    assert tri_area(mesh_triangles(g.flap)) == pytest.approx(g.flap.merged().faces_areas.sum())
