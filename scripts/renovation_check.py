"""Fingerprints of the training's behaviour, to check that a refactoring leaves it bit-identical.

Records, for the default config, ``configs/paper.yaml`` and every ``benchmarks/configs/*.yaml``: the sha256 of the
weights after a 3-epoch training on a shipped map and the step loss (float64 repr) of one fixed seeded batch; for
every ``models/*.pt`` and ``tests/fixtures/*.pt``: the stored config as a flat dict of settings (the values the loader
gives, whatever the nesting). Run it before and after a change and compare the two JSON files::

    python scripts/renovation_check.py --out before.json
    python scripts/renovation_check.py --out after.json --compare before.json
"""

from __future__ import annotations

import argparse
import glob
import hashlib
import json
import sys
from pathlib import Path

import torch

ROOT = Path(__file__).resolve().parents[1]


def flat(d: dict, prefix: str = "") -> dict:
    """Nested settings -> {dotted path: value}."""
    out = {}
    for k, v in d.items():
        if isinstance(v, dict):
            out.update(flat(v, f"{prefix}{k}."))
        else:
            out[prefix + k] = v
    return out


RENAMED = {f"train.{old}": f"train.{new}" for old, new in {
    "loss": "eikonal.form", "lower_bound_weight": "lower_bound.weight", "upper_bound_weight": "upper_bound.weight",
    "path_bound_weight": "path_bound.weight", "path_bound_pairs": "path_bound.pairs",
    "path_bound_chains": "path_bound.chains", "path_bound_lower": "path_bound.lower", "seam_weight": "seam.weight",
    "wall_normal_weight": "wall_normal.weight", "wall_normal_inward": "wall_normal.inward", "td_weight": "td.weight",
    "td_pairs": "td.pairs", "td_step": "td.step", "td_horizon": "td.horizon", "td_guard": "td.guard",
    "td_cost_points": "td.cost_points", "td_from": "td.start", "mine_fraction": "mining.fraction",
    "mine_every": "mining.every", "mine_queries": "mining.queries", "mine_from": "mining.start"}.items()}
"""Settings of the flat training config (before the loss terms were declared) -> their dotted path since."""
GONE = {"train.time_weight": 0.0, "train.td_directions": 0, "train.weight_decay": 0.0, "train.paper_weight": None,
        "decomposition.min_free_fraction": 0.0, "speed.margin": 0.0}
"""Settings removed since, with the only value that behaves as the code without them (None: any)."""


def same_settings(old: dict, new: dict) -> dict:
    """Differences between a config recorded before the loss terms were declared and one recorded after."""
    diff = {}
    for k, v in old.items():
        if k in GONE:
            if GONE[k] is not None and v != GONE[k]:
                diff[k] = (v, "removed")
        elif new.get(RENAMED.get(k, k), "missing") != v:
            diff[k] = (v, new.get(RENAMED.get(k, k), "missing"))
    covered = {RENAMED.get(k, k) for k in old}
    diff.update({k: ("missing", new[k]) for k in new if k not in covered and k not in old})
    return diff


def configs() -> dict:
    from fbnt_ompl.field.config import FieldConfig
    from fbnt_ompl.train.options import read_field_config

    out = {"default": FieldConfig()}
    for p in [ROOT / "configs/paper.yaml", *sorted((ROOT / "benchmarks/configs").glob("*.yaml"))]:
        out[str(p.relative_to(ROOT))] = read_field_config(str(p))
    return out


def step_loss(world, cfg) -> str:
    from fbnt_ompl.train import trainer

    torch.manual_seed(0)
    model = trainer.build_model(world, cfg)
    from fbnt_ompl.train.sampler import PairSampler

    b = PairSampler(world, model.dec, cfg, seed=0).batch(600)
    if hasattr(trainer, "_step_loss"):
        from fbnt_ompl.train.losses.td import TDRollout

        rollout = TDRollout(world, cfg) if cfg.train.td_weight > 0 else None
        loss = trainer._step_loss(model, b, cfg, rollout, 1.0, None)
    else:
        from fbnt_ompl.train.losses import StepLoss

        loss = StepLoss(model, world, cfg)(b, 1.0, None)
    return repr(float(loss))


def weights(world, cfg) -> str:
    from fbnt_ompl.train.trainer import train

    cfg.train.epochs = 3
    model, _ = train(world, cfg, progress=False)
    h = hashlib.sha256()
    for k, v in sorted(model.state_dict().items()):
        h.update(k.encode())
        h.update(v.detach().cpu().contiguous().numpy().tobytes())
    return h.hexdigest()


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", required=True)
    ap.add_argument("--compare")
    ap.add_argument("--map", default="cabin")
    ap.add_argument("--checkpoints-only", action="store_true")
    a = ap.parse_args()
    torch.set_num_threads(1)
    from fbnt_ompl.core.maps.registry import load_map
    from fbnt_ompl.field.checkpoint import read_checkpoint, stored_config

    world = load_map(a.map)
    rec = {"training": {}, "step_loss": {}, "checkpoints": {}}
    for name, cfg in ({} if a.checkpoints_only else configs()).items():
        rec["step_loss"][name] = step_loss(world, cfg)
        rec["training"][name] = weights(world, cfg)
        print(name, rec["step_loss"][name], rec["training"][name][:16], flush=True)
    for p in sorted(glob.glob(str(ROOT / "models/*.pt")) + glob.glob(str(ROOT / "tests/fixtures/*.pt"))):
        cfg = stored_config(read_checkpoint(p)["config"])
        rec["checkpoints"][str(Path(p).relative_to(ROOT))] = flat(cfg.to_dict())
    Path(a.out).write_text(json.dumps(rec, indent=1, sort_keys=True))
    if a.compare:
        old = json.loads(Path(a.compare).read_text())
        bad = 0
        for part in rec:
            for k in sorted(set(old[part]) | set(rec[part])):
                o, n = old[part].get(k), rec[part].get(k)
                if part == "checkpoints" and isinstance(o, dict) and isinstance(n, dict):
                    diff = same_settings(o, n)
                    if diff:
                        print(f"DIFF {part} {k}: {diff}")
                        bad += 1
                elif o != n:
                    print(f"DIFF {part} {k}: {o} -> {n}")
                    bad += 1
        print(f"{bad} differences")
        return 1 if bad else 0
    return 0


if __name__ == "__main__":
    sys.exit(main())
