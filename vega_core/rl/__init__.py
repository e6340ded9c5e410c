"""The VEGA agent: charge-aware routing MDP (:mod:`.env`), behaviour cloning (:mod:`.bc`), PPO (:mod:`.ppo`)
and the ``vega`` planners (:mod:`.policy_planner`)."""

from vega_core.paths import ASSETS_DIR

DEFAULT_POLICY = ASSETS_DIR / "policy" / "vega_policy.pt"  #: the shipped policy ("extended-need" action set)
#: the previous shipped policy ("extended" action set, 26-min quick run); select it with VEGA_POLICY=<this path>
EXTENDED_POLICY = ASSETS_DIR / "policy" / "vega_policy_extended.pt"
#: the full ``vega train --config default`` run (8 M PPO steps, 79 min): better on its own (``vega-raw``), not with
#: the deployment guards of ``vega`` (see benchmarks/results/agent.md, section 6); VEGA_POLICY=<this path>
DEFAULT_RUN_POLICY = ASSETS_DIR / "policy" / "vega_policy_default.pt"
PAPER_POLICY = ASSETS_DIR / "policy" / "vega_policy_paper.pt"  #: optional policy trained on the paper's action set
