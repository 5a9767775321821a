"""The training loop's safety nets: a loss spike rolls back to the best state; Ctrl-C returns the best state."""

from __future__ import annotations

import copy

import pytest
import torch

import fbnt_ompl.train.trainer as trainer
from fbnt_ompl.train.losses import StepLoss
from helpers import small_config, walls_world


def _config():
    cfg = small_config(epochs=4, td={"weight": 0.0}, mining={"fraction": 0.0}, progressive_start=1.0, rollback=3.0)
    cfg.train.pairs_per_m2 = 0.0
    return cfg


def _steps_per_epoch(world, cfg) -> int:
    return -(-trainer.epoch_pairs(world, cfg) // cfg.train.batch_size)


def test_a_loss_spike_rolls_back(monkeypatch):
    world, cfg = walls_world(), _config()
    per_epoch = _steps_per_epoch(world, cfg)
    real = StepLoss.forward
    calls = {"n": 0}

    def spiking(*args, **kw):
        calls["n"] += 1
        loss = real(*args, **kw)
        return loss * 1e4 if 2 * per_epoch < calls["n"] <= 3 * per_epoch else loss  # epoch 2 spikes

    monkeypatch.setattr(StepLoss, "forward", spiking)
    model, res = trainer.train(world, cfg, progress=False)
    assert res.rollbacks == 1
    assert res.history[2] > 3 * min(res.history[:2])
    assert res.best_epoch != 2 and res.best_loss < res.history[2]
    assert all(torch.isfinite(p).all() for p in model.parameters())


def test_ctrl_c_returns_the_best_state(monkeypatch):
    world, cfg = walls_world(), _config()
    per_epoch = _steps_per_epoch(world, cfg)
    real = StepLoss.forward
    seen = {"n": 0, "state": None}

    def interrupted(self, *args, **kw):
        seen["n"] += 1
        if seen["n"] == 2 * per_epoch + 1:  # first step of epoch 2: the weights are those after epoch 1
            seen["state"] = copy.deepcopy(self.model.state_dict())
        if seen["n"] == 2 * per_epoch + 2:
            raise KeyboardInterrupt
        return real(self, *args, **kw)

    monkeypatch.setattr(StepLoss, "forward", interrupted)
    model, res = trainer.train(world, cfg, progress=False)
    assert res.interrupted and res.epochs == 2
    assert res.best_epoch == 1  # the loss fell in epoch 1: its state is the best
    for k, v in model.state_dict().items():
        assert torch.equal(v, seen["state"][k]), k


def test_ctrl_c_before_any_epoch_reports_no_epoch(monkeypatch):
    world, cfg = walls_world(), _config()

    def at_once(*args, **kw):
        raise KeyboardInterrupt

    monkeypatch.setattr(StepLoss, "forward", at_once)
    _, res = trainer.train(world, cfg, progress=False)
    assert res.interrupted and res.epochs == 0  # what run_train needs to keep an existing checkpoint


@pytest.mark.parametrize("epochs_done", [0, 2])
def test_run_train_never_overwrites_with_an_interrupted_field(tmp_path, monkeypatch, epochs_done):
    import argparse

    import fbnt_ompl.cli.train as field_cli

    world = walls_world()
    out = tmp_path / "m.pt"
    out.write_bytes(b"the user's finished model")

    def fake_train(w, cfg, device="cpu", progress=True):
        model = trainer.build_model(w, cfg)
        res = trainer.TrainResult()
        res.interrupted, res.epochs = True, epochs_done
        return model, res

    monkeypatch.setattr(trainer, "train", fake_train)
    monkeypatch.setattr(field_cli, "load_map_from_args", lambda args: world)
    args = argparse.Namespace(output=str(out), device="cpu", config=None, robot_radius=0.1, hidden=None,
                              subdomains="2x2", epochs=1, seed=0, no_progress=True, report_queries=0, json=False,
                              workers=None, address=None)
    with pytest.raises(KeyboardInterrupt):
        field_cli.run_train(args)
    assert out.read_bytes() == b"the user's finished model"
    side = tmp_path / "m.interrupted.pt"
    assert side.exists() == (epochs_done > 0)
