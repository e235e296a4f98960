"""Force closure (two-contact antipodal test) and the line caster on known cases."""
from __future__ import annotations

import numpy as np
import pytest
import trimesh

from simbench.dataset.force_closure import (
    LABEL_MUS,
    contacts,
    force_closure_mu,
    line_profile,
    min_clear_width,
    mu_label,
)
from simbench.dataset.protocol import AP_GEOMETRY, LABEL_WIDTHS
from simbench.dataset.raycast import parallel_line_hits, prepare_mesh

PAD, FT = AP_GEOMETRY.pad_length, AP_GEOMETRY.finger_thickness


def _box(size=(0.04, 0.06, 0.08)):
    b = trimesh.creation.box(size)
    b.apply_translation([0, 0, size[2] / 2])
    return prepare_mesh(b.vertices, b.faces)


def _frame(approach, closing):
    x = np.asarray(approach, float) / np.linalg.norm(approach)
    y = np.asarray(closing, float) / np.linalg.norm(closing)
    return np.stack([x, y, np.cross(x, y)], 1)


def test_box_across_parallel_faces_is_antipodal_at_lowest_mu():
    mesh = _box()
    R = _frame([0, 0, -1], [1, 0, 0])          # from above, closing across the 4 cm faces
    mu = force_closure_mu(mesh, R[None], [[0, 0, 0.08]], [0.06], [0.02], PAD, FT)
    assert mu[0] == pytest.approx(0.0, abs=1e-9)
    assert mu_label(mu)[0] == pytest.approx(0.1)


def test_tilted_pinch_needs_friction_equal_to_tangent_of_tilt():
    mesh = _box()
    tilt = np.deg2rad(20)
    R = _frame([0, 0, -1], [np.cos(tilt), np.sin(tilt), 0])   # closing 20° off the face normal
    mu = force_closure_mu(mesh, R[None], [[0, 0, 0.08]], [0.07], [0.02], PAD, FT)
    assert mu[0] == pytest.approx(np.tan(tilt), rel=1e-6)
    assert mu_label(mu)[0] == pytest.approx(0.4)               # tan 20° = 0.364


def test_corner_grasp_is_not_antipodal_below_mu_one():
    mesh = _box()
    # Closing at 45° across the vertical edge at (0.02, 0.03): the pads meet two faces at 90°.
    R = _frame([0, 0, -1], [1, -1, 0])
    mu = force_closure_mu(mesh, R[None], [[0.012, 0.022, 0.08]], [0.04], [0.02], PAD, FT)
    assert mu[0] == pytest.approx(1.0, abs=1e-6)
    assert not np.any(mu[0] <= LABEL_MUS[:-1])                 # not antipodal at μ ≤ 0.9


def test_finger_inside_object_is_invalid_and_width_search_clears_it():
    mesh = _box()
    R = _frame([0, 0, -1], [1, 0, 0])
    prof = line_profile(mesh, R[None], [[0, 0, 0.08]], [0.02], PAD)
    res = contacts(prof, np.array([0.03]), FT)                  # fingers start inside the 4 cm box
    assert not res.valid[0] and np.isinf(res.mu_needed[0])
    w = min_clear_width(prof, LABEL_WIDTHS, FT)
    assert w[0] == pytest.approx(0.05)                          # 4 cm + the first 1 cm step
    assert contacts(prof, w, FT).span[0] == pytest.approx(0.04)


def _min_clear_width_by_definition(prof, candidates, thickness):
    """Each grasp, width and line tested one at a time, straight from the docstring."""
    out = np.full(len(prof.y), np.nan)
    for i in range(len(prof.y)):
        for w in np.sort(candidates):
            h, lines = w / 2, np.flatnonzero(prof.mask[i])
            ys = [prof.y[i, j][np.isfinite(prof.y[i, j])] for j in lines]
            ns = [prof.n[i, j, :len(y), 1] for j, y in zip(lines, ys)]
            enclosed = any(np.any(np.abs(y) < h) for y in ys)
            clear = all(not np.any((y >= lo) & (y <= hi))
                        and np.sum((y < lo) & (n < 0)) <= np.sum((y < lo) & (n > 0))
                        for y, n in zip(ys, ns) for lo, hi in ((h, h + thickness), (-h - thickness, -h)))
            if enclosed and clear:
                out[i] = w
                break
    return out


def test_width_search_matches_its_definition_on_a_cluttered_profile():
    """Grasps of every rotation at points around two boxes, one inside the other's reach."""
    a, b = _box((0.04, 0.06, 0.08)), _box((0.02, 0.02, 0.05))
    v = np.concatenate([a.vertices, b.vertices + [0.045, 0.0, 0.0]])
    mesh = prepare_mesh(v, np.concatenate([a.faces, b.faces + len(a.vertices)]))
    rng = np.random.default_rng(3)
    R = np.stack([_frame([0, 0, -1], [np.cos(t), np.sin(t), 0]) for t in np.linspace(0, np.pi, 7)])
    n = 120
    t = np.column_stack([rng.uniform(-0.03, 0.07, n), rng.uniform(-0.04, 0.04, n), rng.uniform(0.04, 0.1, n)])
    prof = line_profile(mesh, R, t, np.full(n, 0.03), PAD, group=rng.integers(0, len(R), n))
    widths = min_clear_width(prof, LABEL_WIDTHS, FT)
    assert np.array_equal(widths, _min_clear_width_by_definition(prof, LABEL_WIDTHS, FT), equal_nan=True)
    assert 10 < np.isfinite(widths).sum() < n                    # both outcomes occur


def test_sphere_chord_needs_more_friction_off_centre():
    s = trimesh.creation.icosphere(subdivisions=4, radius=0.03)
    mesh = prepare_mesh(s.vertices, s.faces)
    R = _frame([0, 0, -1], [1, 0, 0])
    # Grasp points on the top; lines 0.0075-0.0175 m below them. Through the centre vs 2 cm off.
    mu = force_closure_mu(mesh, np.stack([R, R]), [[0, 0, 0.0125], [0, 0.02, 0.0125]],
                          [0.07, 0.07], [0.02, 0.02], PAD, FT)
    assert mu[0] < 0.1
    assert mu[1] > 0.5


def test_line_hits_are_sorted_crossings_with_outward_normals():
    mesh = _box()
    R = _frame([0, 0, -1], [1, 0, 0])
    y, n = parallel_line_hits(mesh, R[None], np.array([0, 0]), np.array([[0, 0, 0.04], [0, 0, 0.2]]))
    assert y[0, :2] == pytest.approx([-0.02, 0.02])
    assert n[0, 0, 1] == pytest.approx(-1.0) and n[0, 1, 1] == pytest.approx(1.0)
    assert np.all(np.isnan(y[1]))                               # above the box: no crossing


def test_line_hits_match_moller_trumbore_on_random_lines():
    """Random lines of three directions through a cylinder: the crossings of a per-triangle test."""
    cyl = trimesh.creation.cylinder(radius=0.03, height=0.08, sections=24)
    mesh = prepare_mesh(cyl.vertices, cyl.faces)
    rng = np.random.default_rng(7)
    R = np.stack([_frame(a, c) for a, c in (([0, 0, -1], [1, 0, 0]), ([1, 0, -1], [0, 1, 0]),
                                            ([0.3, 1, 0.2], [1, -0.3, 0]))])
    group = rng.integers(0, 3, 300)
    pts = rng.uniform(-0.045, 0.045, (300, 3))
    y, _ = parallel_line_hits(mesh, R, group, pts)
    a, b, c = (mesh.vertices[mesh.faces[:, k]] for k in range(3))
    e1, e2 = b - a, c - a
    for i in range(len(pts)):                                   # Moller-Trumbore, one line at a time
        d = R[group[i]][:, 1]
        pv = np.cross(d, e2)
        det = np.einsum("fj,fj->f", e1, pv)
        tv = pts[i] - a
        q = np.cross(tv, e1)
        with np.errstate(divide="ignore", invalid="ignore"):
            u, v = np.einsum("fj,fj->f", tv, pv) / det, q @ d / det
            s = np.einsum("fj,fj->f", e2, q) / det
            hit = (np.abs(det) > 1e-14) & (u >= 0) & (v >= 0) & (u + v <= 1)
        assert y[i][np.isfinite(y[i])] == pytest.approx(np.sort(s[hit]), abs=1e-9)
    assert 50 < np.isfinite(y[:, 0]).sum() < 300                # lines that miss and lines that hit


def test_inward_wound_mesh_is_reoriented():
    b = trimesh.creation.box([0.04, 0.04, 0.04])
    m = prepare_mesh(b.vertices, b.faces[:, ::-1])
    assert np.all(np.einsum("ij,ij->i", m.normals, b.triangles_center) > 0)
