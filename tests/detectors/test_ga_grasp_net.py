"""GA-Grasp network, grasp head decoding, loss eq. (1)."""

from __future__ import annotations

import time

import pytest
import torch

from simbench.detectors.ga_grasp.head import (
    CylinderGroup,
    decode_grasps,
    fibonacci_views,
    viewpoint_to_matrix,
)
from simbench.detectors.ga_grasp.losses import ga_grasp_loss
from simbench.detectors.ga_grasp.net import (
    GAGraspConfig,
    GAGraspNet,
)
from simbench.nn.sparse_tensor import voxelize

V, M, A, D = 60, 64, 12, 4


def make_scene(n: int = 3000, extent: float = 0.3, seed: int = 0):
    """Table plane z = 0 plus 3 boxes; returns (xyz, feats 9-dim, graspable per point)."""
    g = torch.Generator().manual_seed(seed)
    n_plane = n // 2
    xy = (torch.rand(n_plane, 2, generator=g) - 0.5) * extent
    plane = torch.cat([xy, torch.zeros(n_plane, 1)], 1)
    nrm_plane = torch.tensor([0.0, 0.0, 1.0]).expand(n_plane, 3)
    boxes, nrms = [], []
    per = (n - n_plane) // 3
    centres = torch.tensor([[-0.08, -0.05], [0.06, 0.07], [0.07, -0.08]]) * extent / 0.3
    for c in centres:
        h = 0.04 + 0.02 * torch.rand(1, generator=g)
        u = torch.rand(per, 3, generator=g) - 0.5
        face = torch.randint(0, 5, (per,), generator=g)  # 0..3 sides, 4 top
        p = u * torch.tensor([0.05, 0.05, 1.0])
        nr = torch.zeros(per, 3)
        for f, (ax, sgn) in enumerate([(0, 1), (0, -1), (1, 1), (1, -1)]):
            m = face == f
            p[m, ax] = sgn * 0.025
            nr[m, ax] = float(sgn)
        top = face == 4
        z = (u[:, 2] + 0.5) * h
        z[top] = h
        nr[top, 2] = 1.0
        boxes.append(torch.cat([p[:, :2] + c, z[:, None]], 1))
        nrms.append(nr)
    xyz = torch.cat([plane] + boxes)
    normals = torch.cat([nrm_plane] + nrms)
    rgb = torch.rand(len(xyz), 3, generator=g)
    label = torch.cat([torch.zeros(n_plane), torch.ones(len(xyz) - n_plane)])
    return xyz, torch.cat([rgb, normals, xyz], 1), label


def voxel_inputs(n: int = 3000, extent: float = 0.3, voxel: float = 0.005):
    xyz, feats, label = make_scene(n, extent)
    x, inv = voxelize(xyz, feats, voxel)
    vl = torch.zeros(len(x)).scatter_reduce_(
        0, inv, label, reduce="amax", include_self=False
    )
    return x, vl


def small_cfg(w: float = 0.25) -> GAGraspConfig:
    return GAGraspConfig(
        width_multiplier=w, num_views=V, num_seeds=M, num_angles=A, num_depths=D
    )


def fixed_targets(seed: int = 1):
    g = torch.Generator().manual_seed(seed)
    view = torch.rand(1, M, V, generator=g)
    score = torch.rand(1, M, A, D, generator=g)
    score = torch.where(score > 0.6, score, torch.zeros_like(score))
    width = 0.01 + 0.07 * torch.rand(1, M, A, D, generator=g)
    return {"view_landscape": view, "grasp_score": score, "grasp_width": width}


def test_forward_shapes_and_decode() -> None:
    torch.manual_seed(0)
    x, vl = voxel_inputs()
    net = GAGraspNet(small_cfg())
    out = net(x, graspable=vl, voxel_xyz=x.feats[:, 6:9])
    assert out["grasp_preds"].shape == (1, M, A, D, 2)
    assert out["view_logits"].shape == (1, M, V)
    assert out["seed_xyz"].shape == (1, M, 3)
    assert out["seed_feats"].shape == (1, M, net.feat_dim + 3)
    assert [len(z) for z in out["prune_logits"]] == [
        len(c) for c in out["prune_coords"]
    ]
    assert len(out["prune_logits"][2]) == len(x)
    # Training-mode seeds are GT graspable voxels.
    assert bool((vl[out["seed_index"][0]] > 0.5).all())
    net.eval()
    with torch.no_grad():
        out = net(x, voxel_xyz=x.feats[:, 6:9])
    assert out["grasp_preds"].shape == (1, M, A, D, 2)
    rows = decode_grasps(out, per_seed=2)[0]
    assert rows.shape == (2 * M, 17)
    assert torch.isfinite(rows).all()
    R = rows[:, 4:13].reshape(-1, 3, 3).double()
    eye = torch.eye(3, dtype=torch.float64).expand_as(R)
    assert torch.allclose(R.transpose(1, 2) @ R, eye, atol=1e-5)
    assert torch.allclose(
        torch.det(R), torch.ones(len(R), dtype=torch.float64), atol=1e-5
    )
    assert bool(((rows[:, 1] >= 0) & (rows[:, 1] <= 0.085)).all())
    assert bool(((rows[:, 0] >= 0) & (rows[:, 0] <= 1)).all())
    assert torch.allclose(rows[:, 2], torch.full((2 * M,), 0.02))
    assert bool((rows[:, 16] == -1).all())
    # Approach axis = -view direction of the chosen view.
    approach = R[:, :, 0].float().view(M, 2, 3)[:, 0]
    assert torch.allclose(approach, -out["view_dirs"][0], atol=1e-5)


def test_rotation_helpers() -> None:
    views = fibonacci_views(300)
    assert torch.allclose(views.norm(dim=1), torch.ones(300), atol=1e-6)
    a = torch.cat([-views, torch.tensor([[0.0, 0.0, 1.0], [0.0, 0.0, -1.0]])])
    ang = torch.rand(len(a)) * 3.14
    R = viewpoint_to_matrix(a, ang).double()
    assert torch.allclose(
        torch.det(R), torch.ones(len(a), dtype=torch.float64), atol=1e-5
    )
    assert torch.allclose(
        R[:, :, 0].float(), a / a.norm(dim=1, keepdim=True), atol=1e-6
    )


def test_cylinder_group_sees_only_its_gripper_cylinder() -> None:
    torch.manual_seed(0)
    grp = CylinderGroup(4, 8, nsample=4)
    R = torch.eye(3).expand(1, 3, 3, 3)  # gripper frame = world: approach +x
    f = torch.randn(1, 3, 4)

    def first(xyz: list[list[float]]) -> torch.Tensor:
        return grp(torch.tensor([xyz]), f, R)[0, 0]

    alone = first([[0, 0, 0], [0.5, 0, 0], [0, 0.5, 0]])  # both far outside
    behind = first([[0, 0, 0], [-0.03, 0.0, 0.0], [0, 0.5, 0]])  # 3 cm against the approach
    beside = first([[0, 0, 0], [0.0, 0.06, 0.0], [0, 0.5, 0]])  # 6 cm off axis > 5 cm radius
    inside = first([[0, 0, 0], [0.02, 0.03, 0.0], [0, 0.5, 0]])
    assert torch.equal(alone, behind) and torch.equal(alone, beside)
    assert not torch.allclose(alone, inside)
    # The offsets are read in the gripper frame: turning the frame about the approach axis
    # by 90° maps a neighbour along +closing to one along +height.
    Rx = torch.tensor([[1.0, 0, 0], [0, 0, -1.0], [0, 1.0, 0]]).expand(1, 3, 3, 3)
    a = grp(torch.tensor([[[0, 0, 0], [0.01, 0.02, 0.0], [0, 0.5, 0]]]), f, R)[0, 0]
    b = grp(torch.tensor([[[0, 0, 0], [0.01, 0.0, 0.02], [0, 0.5, 0]]]), f, Rx)[0, 0]
    assert torch.allclose(a, b, atol=1e-6)


def test_loss_backward_and_overfit() -> None:
    torch.manual_seed(0)
    x, vl = voxel_inputs()
    net = GAGraspNet(small_cfg())
    tg = fixed_targets()

    def label_fn(xyz: torch.Tensor, idx: torch.Tensor) -> dict[str, torch.Tensor]:
        return tg  # seeds are deterministic in training mode (FPS from index 0)

    out = net(x, graspable=vl, label_fn=label_fn, voxel_xyz=x.feats[:, 6:9])
    targets = {"graspable": vl, **tg}
    losses = ga_grasp_loss(out, targets)
    for k, v in losses.items():
        assert torch.isfinite(v), k
    assert all(
        float(losses[k].detach()) > 0
        for k in ("L_gp", "L_v", "L_a", "L_d", "L_s", "L_w")
    )
    losses["loss"].backward()
    for name, p in net.named_parameters():
        assert p.grad is not None, name
        assert torch.isfinite(p.grad).all(), name
    # Overfit one fixed batch.
    opt = torch.optim.Adam(net.parameters(), lr=3e-3)
    first = last = None
    for step in range(25):
        opt.zero_grad()
        out = net(x, graspable=vl, label_fn=label_fn, voxel_xyz=x.feats[:, 6:9])
        loss = ga_grasp_loss(out, targets)["loss"]
        loss.backward()
        opt.step()
        if step == 0:
            first = float(loss.detach())
        last = float(loss.detach())
    print(f"\noverfit: loss {first:.3f} -> {last:.3f}")
    assert last < 0.7 * first


@pytest.mark.parametrize("w", [1.0, 0.5])
def test_forward_timing_20k(w: float) -> None:
    """Print (don't assert) one CPU forward on 20 000 points, V = 300, M = 1024."""
    torch.manual_seed(0)
    x, vl = voxel_inputs(n=20000, extent=0.6)
    net = GAGraspNet(GAGraspConfig(width_multiplier=w)).eval()
    with torch.no_grad():
        t0 = time.perf_counter()
        out = net(x, voxel_xyz=x.feats[:, 6:9])  # inference (pruning)
        t1 = time.perf_counter()
    net.train()
    with torch.no_grad():
        t2 = time.perf_counter()
        net(x, graspable=vl, voxel_xyz=x.feats[:, 6:9])  # training mode, no pruning
        t3 = time.perf_counter()
    print(
        f"\nGA-Grasp w={w}: {net.num_parameters():,} params, {len(x)} voxels; "
        f"forward eval {t1 - t0:.2f} s (kept {int(out['graspable_mask'].sum())} final voxels), "
        f"train-mode {t3 - t2:.2f} s"
    )
    assert out["grasp_preds"].shape == (1, 1024, 12, 4, 2)
