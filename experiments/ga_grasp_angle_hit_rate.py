"""How often GA-Grasp's best (angle, depth) cell holds a positive label, against chance.

    python experiments/ga_grasp_angle_hit_rate.py MODEL_PT SPLIT N_VIEWS

On N random views of SPLIT (data/table4-grasp), the network is run with the ground-truth
graspable voxels and, per seed, the ground-truth view (nearest-view labels, no spreading, so
every weights file is measured against the same targets). Printed means over views:
``hit`` = share of positive seeds whose argmax score cell has a label (``chance`` = share of
positive cells), ``hit_a`` / ``chance_a`` the same for the angle alone; ``q_chosen`` /
``q_best`` the label score at the chosen / best cell; ``viewpos`` = share of positive seeds
whose *predicted* view holds a label (``viewhit_chance`` = share of labelled views).
"""
import sys

import numpy as np
import torch

from simbench.detectors.ga_grasp.data import GraspViewDataset, collate
from simbench.detectors.ga_grasp.net import GAGraspNet
from simbench.detectors.ga_grasp.targets import SeedTargeter
from simbench.detectors.ga_grasp.train import config_from_dict

torch.set_num_threads(2)
w = sys.argv[1]; split = sys.argv[2]; n = int(sys.argv[3])
ck = torch.load(w, weights_only=False)
cfg = config_from_dict(ck["config"]); net = GAGraspNet(cfg); net.load_state_dict(ck["model"]); net.eval()
ds = GraspViewDataset("data/table4-grasp", split, cfg)
rng = np.random.default_rng(0); idx = rng.choice(len(ds), n, replace=False)
acc = {k: [] for k in ["chance", "hit", "hit_a", "chance_a", "q_chosen", "q_best", "viewpos", "viewhit_chance"]}
for i in idx:
    b = collate([ds.get(int(i))])
    t = SeedTargeter(b["labels"], cfg.num_views, cfg.num_angles, cfg.num_depths, 0.02)
    with torch.no_grad():
        out = net(b["x"], graspable=b["graspable"], label_fn=t, voxel_xyz=b["voxel_xyz"])
    q = out["seed_targets"]["grasp_score"][0]  # M,A,D
    s = out["grasp_preds"][0, ..., 0]
    M, A, D = q.shape
    pos = q.reshape(M, -1).max(-1).values > 0
    qf, sf = q.reshape(M, -1)[pos], s.reshape(M, -1)[pos]
    ch = sf.argmax(-1)
    acc["chance"].append(float((qf > 0).float().mean()))
    acc["hit"].append(float((qf.gather(1, ch[:, None])[:, 0] > 0).float().mean()))
    qa = q[pos].amax(-1); sa = torch.logsumexp(s[pos], -1)
    acc["chance_a"].append(float((qa > 0).float().mean()))
    acc["hit_a"].append(float((qa.gather(1, sa.argmax(-1)[:, None])[:, 0] > 0).float().mean()))
    acc["q_chosen"].append(float(qf.gather(1, ch[:, None]).mean())); acc["q_best"].append(float(qf.max(-1).values.mean()))
    land = out["seed_targets"]["view_landscape"][0]; vl = out["view_logits"][0]
    pv = vl.argmax(-1)
    acc["viewpos"].append(float((land[pos].gather(1, pv[pos][:, None])[:, 0] > 0).float().mean()))
    acc["viewhit_chance"].append(float((land[pos] > 0).float().mean()))
print(w, split, {k: round(float(np.mean(v)), 3) for k, v in acc.items()})
