"""Reward of the VEGA MDP (paper eq. reward): ``r = r_base + r_bat + r_chg + r_term``, every coefficient here.

Two presets:

- ``"paper"``: the paper's structure (step penalty, progress, proximity, SoC penalties below 15 % and
  15-25 %, low-SoC charge-start bonus, invalid-charge penalty, urgency-scaled charging rewards, +1000 arrival,
  depletion and timeout penalties). The paper does not publish its coefficients; these were chosen here.
- ``"time"``: the return is (minus) trip time plus potential-style progress shaping: 100 per hour of driving
  or charging against 1 per km of progress (so driving towards the goal at 100 km/h nets about zero and every
  charging minute costs), a tiny step penalty, only a small penalty below 5 %, no charging bonuses, larger
  depletion / timeout penalties. It lets the return prefer the cheap low-SoC part of the charging curve that
  the paper's 15 % / 25 % penalties discourage (proposed to close the total-time gap to ``optimal``).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, replace

from vega_core.rl.features import CRITICAL_SOC_PCT, LOW_SOC_PCT, NEAR_CHARGER_KM


@dataclass(frozen=True)
class RewardConfig:
    """All reward coefficients of the MDP.

    Attributes
    ----------
    step_penalty : float
        Subtracted every step (paper: 1).
    progress_per_km : float
        Reward per km of reduced haversine distance to the goal (negative when moving away).
    proximity_km : float
        Radius around the goal where the proximity incentive applies, km.
    proximity_bonus : float
        Per-step bonus ``proximity_bonus * (1 - D_t / proximity_km)`` inside ``proximity_km``.
    critical_soc_pct : float
        SoC below which the large safety penalty applies, % (paper: 15).
    critical_penalty : float
        Per-step penalty while ``b_t < critical_soc_pct``.
    low_soc_pct : float
        Upper bound of the moderate-penalty band ``[critical, low)``, % (paper: 25).
    low_penalty : float
        Per-step penalty while ``critical <= b_t < low``.
    charge_start_bonus : float
        Bonus for starting a charge session while ``b_t < low_soc_pct`` and within ``NEAR_CHARGER_KM``.
    invalid_charge_penalty : float
        Penalty for a charge action that is not allowed (no charger / SoC at the cap) or a padded move.
    charge_step_reward : float
        Per charge action, scaled by urgency ``1 - b_start / b_max`` of the session.
    charge_complete_reward : float
        On reaching the cap in a session, scaled by the same urgency.
    arrival_bonus : float
        Terminal reward when ``D_t < 5 km`` (paper: +1000).
    depletion_penalty : float
        Terminal penalty when ``b_t <= 0``.
    timeout_penalty : float
        Penalty when ``t >= N_max`` (truncation).
    time_penalty_per_h : float
        Penalty per hour of elapsed trip time (driving + charging); 0 in the paper preset.
    """

    step_penalty: float = 1.0
    progress_per_km: float = 1.0
    proximity_km: float = 20.0
    proximity_bonus: float = 2.0
    critical_soc_pct: float = CRITICAL_SOC_PCT
    critical_penalty: float = 10.0
    low_soc_pct: float = LOW_SOC_PCT
    low_penalty: float = 2.0
    charge_start_bonus: float = 20.0
    invalid_charge_penalty: float = 10.0
    charge_step_reward: float = 1.0
    charge_complete_reward: float = 10.0
    arrival_bonus: float = 1000.0
    depletion_penalty: float = 500.0
    timeout_penalty: float = 200.0
    time_penalty_per_h: float = 0.0

    def to_dict(self) -> dict:
        return asdict(self)

    @classmethod
    def preset(cls, name: str) -> RewardConfig:
        """``"paper"`` or ``"time"`` (see the module docstring)."""
        if name == "paper":
            return cls()
        if name == "time":
            return replace(cls(), step_penalty=0.1, time_penalty_per_h=100.0, critical_soc_pct=5.0,
                           critical_penalty=2.0, low_soc_pct=5.0, low_penalty=0.0, charge_start_bonus=0.0,
                           charge_step_reward=0.0, charge_complete_reward=0.0, depletion_penalty=1000.0,
                           timeout_penalty=500.0)
        raise ValueError(f"unknown reward preset {name!r}: use 'paper' or 'time'")


def step_reward(cfg: RewardConfig, *, d_prev_km: float, d_now_km: float, soc_pct: float, dt_h: float,
                charged: bool, session_started: bool, session_completed: bool, session_start_soc_pct: float,
                cap_pct: float, dist_charger_km: float, invalid: bool, arrived: bool, depleted: bool,
                timed_out: bool) -> tuple[float, dict[str, float]]:
    """Reward of one transition and its four components.

    Parameters
    ----------
    d_prev_km, d_now_km : float   haversine distance to goal before / after the step, km
    soc_pct : float               SoC after the step, %
    dt_h : float                  elapsed time of the step, h
    charged : bool                a valid charge action was applied
    session_started, session_completed : bool  first charge action of a session / the session reached the cap
    session_start_soc_pct : float SoC at the start of the session, %
    cap_pct : float               b_max, %
    dist_charger_km : float       distance from the node to the nearest charger, km
    invalid : bool                masked action taken (no-op)
    arrived, depleted, timed_out : bool  termination flags

    Returns
    -------
    (reward, {"base", "bat", "chg", "term"})
    """
    base = -cfg.step_penalty + cfg.progress_per_km * (d_prev_km - d_now_km) - cfg.time_penalty_per_h * dt_h
    if d_now_km < cfg.proximity_km:
        base += cfg.proximity_bonus * (1.0 - d_now_km / cfg.proximity_km)
    bat = 0.0
    if soc_pct < cfg.critical_soc_pct:
        bat -= cfg.critical_penalty
    elif soc_pct < cfg.low_soc_pct:
        bat -= cfg.low_penalty
    chg = 0.0
    urgency = max(0.0, 1.0 - session_start_soc_pct / cap_pct)
    if session_started and session_start_soc_pct < cfg.low_soc_pct and dist_charger_km < NEAR_CHARGER_KM:
        bat += cfg.charge_start_bonus
    if charged:
        chg += cfg.charge_step_reward * urgency
        if session_completed:
            chg += cfg.charge_complete_reward * urgency
    if invalid:
        chg -= cfg.invalid_charge_penalty
    term = 0.0
    if arrived:
        term += cfg.arrival_bonus
    if depleted:
        term -= cfg.depletion_penalty
    if timed_out:
        term -= cfg.timeout_penalty
    return base + bat + chg + term, {"base": base, "bat": bat, "chg": chg, "term": term}
