"""PPS datasets in the offline-RL libraries people use, each checked against the real library.

- Stable-Baselines3: :func:`to_sb3_replay_buffer`, compared with what SB3's own ``add``
  stores, sampled, and trained on offline by an SB3 ``SAC``.
- CORL-style single-file implementations: :func:`to_d4rl_dict` through a copy of CORL's
  ``ReplayBuffer`` and state normalisation.
- TorchRL: :func:`to_torchrl_replay_buffer`, checked against the layout of TorchRL's own
  ``MinariExperienceReplay`` reading the same local dataset, and trained on by ``SACLoss``.

Two datasets: a real PPS one (DoubleIntegrator: float64 observations, actions in [-1, 1],
often exactly at the bounds, every episode truncated) and a synthetic Pendulum-v1 one
written by the same writer (float32 observations, actions in [-2, 2], episodes that
terminate and episodes that are truncated).
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import minari
import numpy as np
import pytest
import torch

from pps_explore import PlannerExplorer, make_env, to_d4rl_dict
from pps_explore.data.converters import to_sb3_replay_buffer
from tests.helpers import write_pendulum_dataset

pytestmark = pytest.mark.usefixtures("one_torch_thread")

PPS_ID = "test/doubleintegrator/loaders-v0"
MIXED_ID = "test/pendulum/loaders-v0"
PPS_STEPS = 500
MIXED_LENGTHS = (7, 5, 9, 4, 6, 3)
MIXED_TERMINATED = (0, 2, 5)  # the other episodes are truncated


@pytest.fixture(scope="module")
def loaders_root(tmp_path_factory):
    """A Minari root with both datasets (made once)."""
    root = tmp_path_factory.mktemp("loaders-minari")
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("MINARI_DATASETS_PATH", str(root))
        PlannerExplorer(make_env("DoubleIntegrator")).collect(PPS_STEPS, dataset_id=PPS_ID)
        write_pendulum_dataset(MIXED_ID, MIXED_LENGTHS, MIXED_TERMINATED, seed=7)
    return root


@pytest.fixture(params=[PPS_ID, MIXED_ID], ids=["pps", "mixed"])
def dataset(request, loaders_root, minari_root, monkeypatch):
    monkeypatch.setenv("MINARI_DATASETS_PATH", str(loaders_root))
    return minari.load_dataset(request.param)


@pytest.fixture
def pps(loaders_root, minari_root, monkeypatch):
    monkeypatch.setenv("MINARI_DATASETS_PATH", str(loaders_root))
    return minari.load_dataset(PPS_ID)


def _sb3_sac(dataset, **kwargs: Any):
    from stable_baselines3 import SAC
    from stable_baselines3.common.logger import Logger

    model = SAC(
        "MlpPolicy",
        dataset.recover_environment(),
        buffer_size=1,  # replaced by the dataset's buffer
        policy_kwargs={"net_arch": [16, 16]},
        seed=0,
        device="cpu",
        **kwargs,
    )
    model.set_logger(Logger(folder=None, output_formats=[]))
    return model


# --------------------------------------------------------------------------- SB3


def test_sb3_buffer_holds_every_transition(dataset) -> None:
    from stable_baselines3.common.buffers import ReplayBuffer

    d = to_d4rl_dict(dataset)
    n = dataset.total_steps
    rb = to_sb3_replay_buffer(dataset)
    assert isinstance(rb, ReplayBuffer)
    assert rb.n_envs == 1 and rb.buffer_size == rb.size() == n and rb.full and rb.pos == 0
    assert rb.handle_timeout_termination and not rb.optimize_memory_usage
    assert rb.device == torch.device("cpu")
    assert rb.observations.dtype == dataset.observation_space.dtype
    np.testing.assert_array_equal(rb.observations[:, 0], d["observations"])
    np.testing.assert_array_equal(rb.next_observations[:, 0], d["next_observations"])
    scaled = _sb3_sac(dataset).policy.scale_action(d["actions"])  # SB3's own scaling
    np.testing.assert_array_equal(rb.actions[:, 0], scaled)
    assert np.abs(rb.actions).max() <= 1.0
    if dataset.spec.dataset_id == MIXED_ID:  # Box(-2, 2): the scales differ
        np.testing.assert_allclose(rb.actions[:, 0], d["actions"] / 2.0, rtol=1e-6)
    else:  # Box(-1, 1): the identity, up to SB3's float32 rounding
        np.testing.assert_allclose(rb.actions[:, 0], d["actions"], rtol=0, atol=1.2e-7)
    np.testing.assert_array_equal(rb.rewards[:, 0], d["rewards"].astype(np.float32))
    np.testing.assert_array_equal(rb.dones[:, 0], d["terminals"] | d["timeouts"])
    np.testing.assert_array_equal(rb.timeouts[:, 0], d["timeouts"] & ~d["terminals"])
    # what SAC.train bootstraps with: done = termination, never a truncation
    np.testing.assert_array_equal(rb.dones[:, 0] * (1 - rb.timeouts[:, 0]), d["terminals"])


def test_sb3_buffer_equals_what_sb3s_add_stores(dataset) -> None:
    """The buffer SB3's collect_rollouts would fill from these episodes via a DummyVecEnv."""
    from stable_baselines3.common.buffers import ReplayBuffer

    model = _sb3_sac(dataset)
    n = dataset.total_steps
    ours = to_sb3_replay_buffer(dataset, buffer_size=n + 3)
    theirs = ReplayBuffer(n + 3, dataset.observation_space, dataset.action_space, device="cpu")
    for ep in dataset.iterate_episodes():
        for t in range(len(ep.actions)):
            terminated, truncated = bool(ep.terminations[t]), bool(ep.truncations[t])
            theirs.add(
                ep.observations[t][None],
                ep.observations[t + 1][None],  # infos["terminal_observation"] at the end
                model.policy.scale_action(ep.actions[t][None]),
                np.array([ep.rewards[t]]),
                np.array([terminated or truncated]),
                [{"TimeLimit.truncated": truncated and not terminated}],  # DummyVecEnv's
            )
    for name in ("observations", "next_observations", "actions", "rewards", "dones", "timeouts"):
        np.testing.assert_array_equal(getattr(ours, name), getattr(theirs, name), err_msg=name)
    assert (ours.pos, ours.full, ours.size()) == (theirs.pos, theirs.full, n) == (n, False, n)


def test_sb3_sample_gives_done_only_at_terminations(dataset) -> None:
    d = to_d4rl_dict(dataset)
    rb = to_sb3_replay_buffer(dataset)
    # a sampled transition is found by its contents; PPS repeats some (extensions from
    # one node), and then every row with that key is the same transition
    fields = ("observations", "actions", "next_observations", "rewards")
    rows_of: dict[tuple[bytes, ...], list[int]] = {}
    for i, key in enumerate(zip(*(getattr(rb, f)[:, 0] for f in fields), strict=True)):
        rows_of.setdefault(tuple(x.tobytes() for x in key), []).append(i)
    np.random.seed(0)  # SB3 samples with NumPy's global RNG
    batch = rb.sample(4 * dataset.total_steps)
    sampled = (batch.observations, batch.actions, batch.next_observations, batch.rewards[:, 0])
    candidates = [
        rows_of[tuple(x.tobytes() for x in key)]
        for key in zip(*(t.numpy() for t in sampled), strict=True)
    ]
    assert all(len(set(d["terminals"][c])) == 1 for c in candidates)
    rows = np.array([c[0] for c in candidates])
    assert batch.dones.shape == batch.rewards.shape == (len(rows), 1)
    np.testing.assert_array_equal(batch.dones.numpy()[:, 0], d["terminals"][rows])
    np.testing.assert_array_equal(batch.next_observations.numpy(), d["next_observations"][rows])
    truncated = np.array([d["timeouts"][c].all() for c in candidates])
    assert truncated.any() and not batch.dones.numpy()[truncated].any()
    if dataset.spec.dataset_id == MIXED_ID:
        assert d["terminals"][rows].any()


def test_sb3_buffer_options(pps) -> None:
    d = to_d4rl_dict(pps)
    n = pps.total_steps
    larger = to_sb3_replay_buffer(pps, buffer_size=n + 10)  # room for online transitions
    assert (larger.buffer_size, larger.size(), larger.pos, larger.full) == (n + 10, n, n, False)
    assert not larger.observations[n:].any() and not larger.dones[n:].any()
    with pytest.raises(ValueError, match="buffer_size"):
        to_sb3_replay_buffer(pps, buffer_size=n - 1)
    mixed = minari.load_dataset(MIXED_ID)
    unscaled = to_sb3_replay_buffer(mixed, scale_actions=False)
    np.testing.assert_array_equal(unscaled.actions[:, 0], to_d4rl_dict(mixed)["actions"])
    assert np.abs(unscaled.actions).max() > 1.0

    class Unbounded:
        def __init__(self, dataset: Any) -> None:
            self._dataset = dataset

        action_space = gym.spaces.Box(-np.inf, np.inf, (1,), np.float32)

        def __getattr__(self, name: str) -> Any:
            return getattr(self._dataset, name)

    with pytest.raises(ValueError, match="scale_actions=False"):
        to_sb3_replay_buffer(Unbounded(pps))
    kept = to_sb3_replay_buffer(Unbounded(pps), scale_actions=False)
    np.testing.assert_array_equal(kept.actions[:, 0], d["actions"])


def test_sb3_sac_trains_offline_on_the_buffer(pps) -> None:
    model = _sb3_sac(pps, batch_size=32)
    model.replay_buffer = to_sb3_replay_buffer(pps, device=model.device)
    before = [p.detach().clone() for p in model.policy.parameters()]
    model.train(gradient_steps=20, batch_size=32)
    assert model._n_updates == 20 and model.num_timesteps == 0  # the env was never stepped
    after = list(model.policy.parameters())
    assert any(not torch.equal(a, b) for a, b in zip(after, before, strict=True))
    assert all(torch.isfinite(p).all() for p in after)
    action, _ = model.predict(to_d4rl_dict(pps)["observations"][:5], deterministic=True)
    assert action.shape == (5, 1) and np.all(np.abs(action) <= 1.0)


# --------------------------------------------------------------------------- CORL


# Copied from CORL (https://github.com/tinkoff-ai/CORL, algorithms/offline/iql.py and the
# other single-file implementations; Apache-2.0): the replay buffer that
# `load_d4rl_dataset(d4rl.qlearning_dataset(env))` fills, and the state normalisation
# their `train()` applies first.  Only the lines that touch the data are kept.
def compute_mean_std(states: np.ndarray, eps: float) -> tuple[np.ndarray, np.ndarray]:
    mean = states.mean(0)
    std = states.std(0) + eps
    return mean, std


def normalize_states(states: np.ndarray, mean: np.ndarray, std: np.ndarray):
    return (states - mean) / std


class CORLReplayBuffer:
    def __init__(self, state_dim: int, action_dim: int, buffer_size: int, device: str = "cpu"):
        """Empty float32 tensors for ``buffer_size`` transitions (CORL's layout)."""
        self._buffer_size = buffer_size
        self._pointer = 0
        self._size = 0
        self._states = torch.zeros((buffer_size, state_dim), dtype=torch.float32, device=device)
        self._actions = torch.zeros((buffer_size, action_dim), dtype=torch.float32, device=device)
        self._rewards = torch.zeros((buffer_size, 1), dtype=torch.float32, device=device)
        self._next_states = torch.zeros(
            (buffer_size, state_dim), dtype=torch.float32, device=device
        )
        self._dones = torch.zeros((buffer_size, 1), dtype=torch.float32, device=device)
        self._device = device

    def _to_tensor(self, data: np.ndarray) -> torch.Tensor:
        return torch.tensor(data, dtype=torch.float32, device=self._device)

    def load_d4rl_dataset(self, data: dict[str, np.ndarray]):
        if self._size != 0:
            raise ValueError("Trying to load data into non-empty replay buffer")
        n_transitions = data["observations"].shape[0]
        if n_transitions > self._buffer_size:
            raise ValueError("Replay buffer is smaller than the dataset you are trying to load!")
        self._states[:n_transitions] = self._to_tensor(data["observations"])
        self._actions[:n_transitions] = self._to_tensor(data["actions"])
        self._rewards[:n_transitions] = self._to_tensor(data["rewards"][..., None])
        self._next_states[:n_transitions] = self._to_tensor(data["next_observations"])
        self._dones[:n_transitions] = self._to_tensor(data["terminals"][..., None])
        self._size += n_transitions
        self._pointer = min(self._size, n_transitions)

    def sample(self, batch_size: int) -> list[torch.Tensor]:
        indices = np.random.randint(0, self._size, size=batch_size)
        return [
            self._states[indices],
            self._actions[indices],
            self._rewards[indices],
            self._next_states[indices],
            self._dones[indices],
        ]


# CORL's own Minari port (algorithms/minari/iql.py, `qlearning_dataset(dataset)`).
def corl_minari_qlearning_dataset(dataset: Any) -> dict[str, np.ndarray]:
    obs, next_obs, actions, rewards, dones = [], [], [], [], []
    for episode in dataset:
        obs.append(episode.observations[:-1].astype(np.float32))
        next_obs.append(episode.observations[1:].astype(np.float32))
        actions.append(episode.actions.astype(np.float32))
        rewards.append(episode.rewards)
        dones.append(episode.terminations)
    return {
        "observations": np.concatenate(obs),
        "actions": np.concatenate(actions),
        "next_observations": np.concatenate(next_obs),
        "rewards": np.concatenate(rewards),
        "terminals": np.concatenate(dones),
    }


def _corl_buffer(data: dict[str, np.ndarray]) -> CORLReplayBuffer:
    n, state_dim = data["observations"].shape
    buffer = CORLReplayBuffer(state_dim, data["actions"].shape[1], buffer_size=n + 5)
    buffer.load_d4rl_dataset(data)
    return buffer


def test_d4rl_dict_has_what_qlearning_dataset_consumers_read(dataset) -> None:
    d = to_d4rl_dict(dataset)
    n = dataset.total_steps
    obs_dim = dataset.observation_space.shape[0]
    assert {"observations", "actions", "rewards", "next_observations", "terminals"} <= set(d)
    assert d["observations"].shape == d["next_observations"].shape == (n, obs_dim)
    assert d["actions"].shape == (n, 1) and d["rewards"].shape == (n,)
    assert d["terminals"].dtype == np.bool_  # as d4rl.qlearning_dataset returns them
    # the same transitions as CORL's own Minari loader, up to its float32 cast
    corl = corl_minari_qlearning_dataset(dataset)
    for key, value in corl.items():
        np.testing.assert_array_equal(d[key].astype(value.dtype), value, err_msg=key)


def test_corl_replay_buffer_holds_the_episodes(dataset) -> None:
    buffer = _corl_buffer(to_d4rl_dict(dataset))
    n = dataset.total_steps
    assert buffer._size == buffer._pointer == n
    for t in (buffer._states, buffer._actions, buffer._rewards, buffer._next_states):
        assert t.dtype == torch.float32
    assert buffer._states.shape == (n + 5, dataset.observation_space.shape[0])
    assert buffer._rewards.shape == buffer._dones.shape == (n + 5, 1)
    row = 0
    for ep in dataset.iterate_episodes():
        for t in range(len(ep.actions)):
            s, a, r, s2, done = (
                x[row].numpy()
                for x in (
                    buffer._states,
                    buffer._actions,
                    buffer._rewards,
                    buffer._next_states,
                    buffer._dones,
                )
            )
            np.testing.assert_array_equal(s, ep.observations[t].astype(np.float32))
            np.testing.assert_array_equal(a, ep.actions[t].astype(np.float32))
            np.testing.assert_array_equal(r, [np.float32(ep.rewards[t])])
            np.testing.assert_array_equal(s2, ep.observations[t + 1].astype(np.float32))
            assert done[0] == float(ep.terminations[t])  # a truncation is no terminal
            row += 1
    assert row == n
    assert buffer._dones[:n].sum().item() == sum(
        bool(ep.terminations[-1]) for ep in dataset.iterate_episodes()
    )
    states, actions, rewards, next_states, dones = buffer.sample(64)
    assert states.shape == next_states.shape and actions.shape == (64, 1)
    assert rewards.shape == dones.shape == (64, 1)


def test_corl_state_normalisation(dataset) -> None:
    d = to_d4rl_dict(dataset)
    mean, std = compute_mean_std(d["observations"], eps=1e-3)  # CORL's train() does this
    d["observations"] = normalize_states(d["observations"], mean, std)
    d["next_observations"] = normalize_states(d["next_observations"], mean, std)
    buffer = _corl_buffer(d)
    n = dataset.total_steps
    raw = to_d4rl_dict(dataset)
    states = buffer._states[:n].numpy()
    np.testing.assert_allclose(states.mean(0), 0.0, atol=1e-5)
    np.testing.assert_allclose(
        states, ((raw["observations"] - mean) / std).astype(np.float32), rtol=1e-6
    )
    np.testing.assert_allclose(
        buffer._next_states[:n].numpy(),
        ((raw["next_observations"] - mean) / std).astype(np.float32),
        rtol=1e-6,
    )


# --------------------------------------------------------------------------- TorchRL


# torchrl 0.14.1 warns at import about its own deprecated weight updaters
TORCHRL_IMPORT_WARNINGS = pytest.mark.filterwarnings(
    "ignore:Creating .*WeightUpdater:DeprecationWarning"
)


def _torchrl() -> None:
    pytest.importorskip("torchrl", reason="the optional [torchrl] extra is not installed")


@TORCHRL_IMPORT_WARNINGS
def test_torchrl_replay_buffer_holds_every_transition(dataset) -> None:
    _torchrl()
    from pps_explore.data.converters import to_torchrl_replay_buffer

    d = to_d4rl_dict(dataset)
    n = dataset.total_steps
    lengths = [len(ep.actions) for ep in dataset.iterate_episodes()]
    for float32 in (False, True):
        rb = to_torchrl_replay_buffer(dataset, batch_size=32, float32=float32)
        assert len(rb) == n
        td = rb[:]
        assert td.batch_size == torch.Size([n])
        cast = (lambda a: a.astype(np.float32)) if float32 else (lambda a: a)
        # TorchRL's TED layout: (observation, action) of the step, its outcome under "next"
        for key, value in (
            ("observation", cast(d["observations"])),
            (("next", "observation"), cast(d["next_observations"])),
            ("action", cast(d["actions"])),
            (("next", "reward"), cast(d["rewards"])[:, None]),
            (("next", "terminated"), d["terminals"][:, None]),  # what to bootstrap on
            (("next", "truncated"), d["timeouts"][:, None]),
            (("next", "done"), (d["terminals"] | d["timeouts"])[:, None]),  # trajectory ends
            ("episode", np.repeat(np.arange(len(lengths)), lengths)),
        ):
            got = td[key].numpy()
            assert got.dtype == value.dtype, key
            np.testing.assert_array_equal(got, value, err_msg=str(key))
    batch = rb.sample()
    assert batch.batch_size == torch.Size([32])
    rows = batch["index"].numpy()
    np.testing.assert_array_equal(batch["next", "terminated"].numpy()[:, 0], d["terminals"][rows])
    larger = to_torchrl_replay_buffer(dataset, buffer_size=n + 4)
    assert len(larger) == n and larger.storage.max_size == n + 4
    with pytest.raises(ValueError, match="buffer_size"):
        to_torchrl_replay_buffer(dataset, buffer_size=n - 1)


@TORCHRL_IMPORT_WARNINGS
def test_torchrl_minari_experience_replay_has_the_same_layout(dataset, tmp_path) -> None:
    """TorchRL's own reader of a local Minari dataset: same keys, shapes and dtypes."""
    _torchrl()
    import torchrl
    from torchrl.data.datasets import MinariExperienceReplay

    from pps_explore.data.converters import to_torchrl_replay_buffer

    dataset_id = dataset.spec.dataset_id
    theirs = MinariExperienceReplay(
        dataset_id,
        batch_size=32,
        root=tmp_path / "torchrl",  # where TorchRL writes its memory-mapped copy
        load_from_local_minari=True,  # read $MINARI_DATASETS_PATH/<id>, no download
    )
    ours = to_torchrl_replay_buffer(dataset, float32=False)
    assert len(theirs) == len(ours) == dataset.total_steps
    their_td, our_td = theirs[:], ours[:].exclude("index")  # the buffer's own bookkeeping
    for key in our_td.keys(include_nested=True, leaves_only=True):
        assert their_td[key].shape == our_td[key].shape, key
        assert their_td[key].dtype == our_td[key].dtype, key
    space = theirs.metadata["action_space"]
    np.testing.assert_array_equal(space.low.numpy(), dataset.action_space.low)
    np.testing.assert_array_equal(space.high.numpy(), dataset.action_space.high)
    if not their_td["observation"].any():
        pytest.xfail(
            f"torchrl {torchrl.__version__}: MinariExperienceReplay fills its data in memory, "
            "then stores it with memmap_like, which keeps shapes but not values (all zeros)"
        )
    for key in our_td.keys(include_nested=True, leaves_only=True):
        np.testing.assert_array_equal(their_td[key].numpy(), our_td[key].numpy(), str(key))


@TORCHRL_IMPORT_WARNINGS
def test_torchrl_sac_loss_trains_on_the_buffer(pps) -> None:
    _torchrl()
    from tensordict.nn import NormalParamExtractor, TensorDictModule
    from torch import nn
    from torchrl.modules import ProbabilisticActor, TanhNormal, ValueOperator
    from torchrl.objectives import SACLoss, SoftUpdate

    from pps_explore.data.converters import to_torchrl_replay_buffer

    torch.manual_seed(0)
    rb = to_torchrl_replay_buffer(pps, batch_size=32)
    net = nn.Sequential(nn.Linear(2, 16), nn.Tanh(), nn.Linear(16, 2), NormalParamExtractor())
    actor = ProbabilisticActor(
        TensorDictModule(net, in_keys=["observation"], out_keys=["loc", "scale"]),
        in_keys=["loc", "scale"],
        distribution_class=TanhNormal,
        distribution_kwargs={"low": -1.0, "high": 1.0},
        return_log_prob=True,
    )

    class Critic(nn.Module):
        def __init__(self) -> None:
            super().__init__()
            self.net = nn.Sequential(nn.Linear(3, 16), nn.Tanh(), nn.Linear(16, 1))

        def forward(self, observation: torch.Tensor, action: torch.Tensor) -> torch.Tensor:
            return self.net(torch.cat([observation, action], -1))

    qvalue = ValueOperator(Critic(), in_keys=["observation", "action"])
    loss = SACLoss(actor, qvalue, fixed_alpha=True, alpha_init=0.1, target_entropy=-1.0)
    loss.make_value_estimator(gamma=0.99)
    optimizer = torch.optim.Adam(loss.parameters(), lr=3e-4)
    target = SoftUpdate(loss, tau=0.005)
    before = [p.detach().clone() for p in net.parameters()]
    for _ in range(5):
        out = loss(rb.sample())
        total = out["loss_actor"] + out["loss_qvalue"]
        optimizer.zero_grad()
        total.backward()
        optimizer.step()
        target.step()
    assert torch.isfinite(total)
    assert any(not torch.equal(a, b) for a, b in zip(net.parameters(), before, strict=True))


@TORCHRL_IMPORT_WARNINGS
def test_every_converter_takes_a_dataset_id(pps) -> None:
    """``to_x("ns/name-v0")`` loads the local dataset and gives what ``to_x(dataset)`` does."""
    from pps_explore import to_d3rlpy_buffer

    from_object = to_d4rl_dict(pps)
    from_id = to_d4rl_dict(PPS_ID)
    assert from_id.keys() == from_object.keys()
    for key, value in from_object.items():
        np.testing.assert_array_equal(from_id[key], value, err_msg=key)

    by_id, by_object = to_d3rlpy_buffer(PPS_ID), to_d3rlpy_buffer(pps)
    assert by_id.transition_count == by_object.transition_count == PPS_STEPS
    for a, b in zip(by_id.episodes, by_object.episodes, strict=True):
        np.testing.assert_array_equal(a.observations, b.observations)
        np.testing.assert_array_equal(a.actions, b.actions)

    sb3_id, sb3_object = to_sb3_replay_buffer(PPS_ID), to_sb3_replay_buffer(pps)
    assert sb3_id.size() == sb3_object.size() == PPS_STEPS
    np.testing.assert_array_equal(sb3_id.observations, sb3_object.observations)
    np.testing.assert_array_equal(sb3_id.actions, sb3_object.actions)

    try:
        import torchrl  # noqa: F401

        from pps_explore.data.converters import to_torchrl_replay_buffer
    except ImportError:
        pass  # the optional [torchrl] extra is not installed
    else:
        rl_id, rl_object = to_torchrl_replay_buffer(PPS_ID), to_torchrl_replay_buffer(pps)
        assert len(rl_id) == len(rl_object) == PPS_STEPS
        np.testing.assert_array_equal(rl_id[:]["observation"], rl_object[:]["observation"])


@pytest.mark.parametrize(
    "name", ["to_d4rl_dict", "to_d3rlpy_buffer", "to_sb3_replay_buffer", "to_torchrl_replay_buffer"]
)
def test_converters_name_what_they_take(name, loaders_root, monkeypatch) -> None:
    import pps_explore.data.converters as converters

    monkeypatch.setenv("MINARI_DATASETS_PATH", str(loaders_root))
    convert = getattr(converters, name)
    with pytest.raises(FileNotFoundError, match="test/nothing/here-v0"):
        convert("test/nothing/here-v0")
    with pytest.raises(ValueError, match="e.g. test/doubleintegrator/loaders-v0"):
        convert("test/doubleintegrator/loaders")  # the id without its version: the hint
    for wrong in (None, 42, ["test/doubleintegrator/loaders-v0"]):
        with pytest.raises(TypeError, match="expected a minari.MinariDataset or a local"):
            convert(wrong)
