"""The training configuration of :mod:`vega_core.rl.ppo` (CleanRL style: a ``@dataclass`` with a docstring per
field), kept free of torch so that ``vega --help`` and ``vega train --help`` build their options without
importing it."""

from __future__ import annotations

from dataclasses import dataclass, fields, replace


@dataclass
class Args:
    """Training configuration. Defaults: the full run (8 M steps or 110 min of PPO, whichever comes first, on a
    2-core CPU; ``assets/policy/vega_policy_table2.pt``, shipped before issue 15, 79 min); ``quick``: a 13-minute PPO time box
    (``assets/policy/vega_policy_quick.pt``;
    ``assets/policy/vega_policy_extended.pt`` came from ``quick --minutes 26 --action-set extended``);
    ``realistic`` (issue 15): randomised library cars, reserves and initial SoC under the realistic defaults
    (terrain, site power), 'vehicle' observation, warm-started from the Table II policy, 45 min
    of PPO (the shipped ``assets/policy/vega_policy.pt``);
    ``tiny``: seconds (tests)."""

    config: str = "default"
    """name of the preset these values came from (default / quick / tiny)"""
    seed: int = 1
    """seed of numpy, torch and the environments"""
    region: str = "us"
    """graph region to train on (paper: the US graph)"""
    vehicle: str = "model3-pino"
    """vehicle preset or JSON file"""
    reward: str = "time"
    """reward preset: 'paper' or 'time' (time-aware variant, see vega_core.rl.reward)"""
    action_set: str = "extended-need"
    """'paper' (haversine-ranked neighbours, charge only at chargers), 'extended' (network-time ranking and
    the drive-to-charger macro action, see vega_core.rl.env) or 'extended-need' (extended + observation
    slots 12 / 25 = SoC needed to reach the next charger ahead)"""
    setting: str = "paper"
    """trip options of every episode: 'paper' (``PlanOptions.paper()``: reserve 0, no overhead, one curve, the
    2022 chargers; the Table II policy) or 'default' (the realistic ``PlanOptions()``: 10 % reserve and arrival,
    5 min per stop, each site's own power, the most recent chargers)"""
    observation: str = "table2"
    """observation set: 'table2' (the paper's 26 values) or 'vehicle' (26 + the car's consumption, range,
    battery and charge-curve minutes, the next charge step's minutes at this site and the reserve; issue 15)"""
    vehicles: str = ""
    """randomised cars ('' = ``vehicle`` only): 'library:N' (N library cars spread over the consumption range,
    the benchmark's five held out, vega_core.rl.conditions) or a comma-separated list; each episode draws one"""
    reserve_min_pct: float = 0.0
    """with ``vehicles``: each episode draws its reserve (= arrival minimum) uniformly from [min, max], %"""
    reserve_max_pct: float = 20.0
    """upper end of the drawn reserve, %"""
    init_policy: str = ""
    """warm start (no behaviour cloning) from this policy file ('shipped': assets/policy/vega_policy.pt, 'table2':
    assets/policy/vega_policy_table2.pt, the Table II policy shipped before issue 15); a Table II policy is
    widened to the 'vehicle' observation with zero weights on the new inputs"""
    workers: int = 0
    """worker processes stepping the environments (0 = in the trainer's process; vega_core.rl.vector)"""
    initial_soc_pct: float = 80.0
    """SoC at the start of every episode, %"""
    start_soc_min_pct: float = 20.0
    """episodes (teacher and PPO) start with SoC uniform in [start_soc_min_pct, initial_soc_pct]"""
    total_timesteps: int = 8_000_000
    """PPO environment steps"""
    minutes: float = 110.0
    """wall-clock time box for the PPO phase (0 = none); progress follows the time when set"""
    num_envs: int = 16
    """environments stepped in lock-step"""
    num_steps: int = 128
    """steps per environment per rollout (batch = num_envs * num_steps = 2048)"""
    batch_growth: int = 2
    """rollout length multiplier in the long-route stage (batch grows during the curriculum)"""
    learning_rate: float = 3e-4
    """Adam learning rate (paper 3e-4)"""
    anneal_lr: bool = True
    """linearly anneal the learning rate to 0 over training progress"""
    gamma: float = 0.99
    """discount (paper 0.99)"""
    gae_lambda: float = 0.95
    """GAE lambda (paper 0.95)"""
    num_minibatches: int = 8
    """minibatches per epoch"""
    update_epochs: int = 4
    """PPO epochs per rollout"""
    clip_coef: float = 0.2
    """PPO clip ratio (paper 0.2)"""
    ent_coef: float = 0.01
    """entropy bonus"""
    vf_coef: float = 0.5
    """value-loss weight"""
    max_grad_norm: float = 0.5
    """gradient clipping"""
    target_kl: float = 0.05
    """stop the epochs of an update early above this approximate KL (0 = never)"""
    reward_scale: float = 0.01
    """rewards are multiplied by this inside PPO (value targets stay O(10))"""
    hidden: int = 128
    """hidden width of actor and critic"""
    nmax_factor: float = 3.0
    """N_max = nmax_factor * D_0 / median edge length (+ charging room)"""
    long_max_km: float = 3000.0
    """upper distance of the final long-route stage, km"""
    bc_pairs: int = 600
    """teacher routes for behaviour cloning (short curriculum stages)"""
    bc_max_km: float = 1500.0
    """longest teacher route, km (beyond the 300 km stage, a third of the routes are long)"""
    bc_epochs: int = 20
    """behaviour-cloning epochs"""
    bc_lr: float = 1e-3
    """behaviour-cloning learning rate"""
    teacher: str = "auto"
    """'astar' (registry), 'path' (time-shortest path + charge-when-needed) or 'auto'"""
    checkpoint: str = ""
    """checkpoint file (default: $VEGA_CACHE/rl/<config>-seed<seed>.ckpt)"""
    checkpoint_every: int = 10
    """updates between checkpoints"""
    resume: bool = False
    """continue from the checkpoint if it exists"""
    out: str = ""
    """where the final policy is written (default: $VEGA_CACHE/runs/vega_policy-<config>-seed<seed>.pt;
    the shipped assets/policy/vega_policy.pt only when given explicitly)"""
    rrd: str = ""
    """rerun recording of training curves and sample rollouts ('' = none)"""
    threads: int = 1
    """torch CPU threads"""
    progress: bool = True
    """rich progress bars"""


CONFIGS: dict[str, dict] = {
    "default": {},
    "quick": {"config": "quick", "minutes": 13.0, "bc_pairs": 360, "bc_epochs": 15, "reward": "time"},
    # issue 15: one policy for every car, terrain and site power, trained on the US under the realistic defaults
    "realistic": {"config": "realistic", "setting": "default", "observation": "vehicle", "vehicles": "library:24",
                  "init_policy": "table2", "bc_pairs": 0, "minutes": 45.0, "workers": 0, "initial_soc_pct": 90.0,
                  "reward": "time"},
    "tiny": {"config": "tiny", "region": "fr", "total_timesteps": 1024, "minutes": 0.0, "num_envs": 4, "num_steps": 64,
             "batch_growth": 1, "bc_pairs": 6, "bc_epochs": 2, "bc_max_km": 60.0, "long_max_km": 200.0,
             "hidden": 32, "checkpoint_every": 2, "update_epochs": 2, "num_minibatches": 2, "progress": False},
}


def make_args(config: str = "default", **overrides) -> Args:
    """:class:`Args` from a named config plus explicit overrides (``None`` values are ignored)."""
    if config not in CONFIGS:
        raise ValueError(f"unknown training config {config!r}: use one of {', '.join(CONFIGS)}")
    names = {f.name for f in fields(Args)}
    bad = set(overrides) - names
    if bad:
        raise ValueError(f"unknown training argument(s) {sorted(bad)}")
    a = replace(Args(), **CONFIGS[config])
    a = replace(a, **{k: v for k, v in overrides.items() if v is not None})
    if not a.out:  # never the shipped policy unless asked for explicitly
        from vega_core.paths import runs_dir

        a = replace(a, out=str(runs_dir() / f"vega_policy-{a.config}-seed{a.seed}.pt"))
    return a
