"""The charger filter of a tab's Settings: which networks a plan may charge at (or avoid), and the least site
power, applied to the next Plan through :class:`~vega_core.planners.options.PlanOptions` (``networks`` /
``exclude_networks``, ``min_kw``: :mod:`vega_core.planners.charger_filter` decides, as for ``vega plan``).

viser has no multi-select, so the networks are a comma-separated text box fed by an "add a network" dropdown
(the graph's networks with their site counts, largest first, and "All networks" to clear the list); a tick box
turns the list into networks to avoid. Every value is checked against the graph's own network names when it
changes (a typo is reported in the tab with the close matches, never a traceback) and again at Plan.

:class:`ChargerSettings` is that part of :class:`~vega_viz.session.ExplorerSession` (a mixin); the functions
are pure (no GUI).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from vega_core.graph.road_graph import RoadGraph

ADD_PROMPT = "Add a network …"  #: the dropdown's resting entry (choosing a network then always fires an update)
ALL_NETWORKS = "All networks"  #: the dropdown entry that clears the list (every network)
NETWORK_LIST_MAX = 80  #: networks listed in the dropdown at most (largest first; the text box takes any)


def network_counts(graph: RoadGraph) -> dict[str, int]:
    """Network -> charging sites of the graph, largest first (unnamed sites left out)."""
    return {n: c for n, c in graph.networks().items() if n}


def network_options(graph: RoadGraph) -> tuple[str, ...]:
    """The "add a network" dropdown's entries: the prompt, "All networks", then ``"Ionity (174 sites)"`` …"""
    nets = list(network_counts(graph).items())[:NETWORK_LIST_MAX]
    return (ADD_PROMPT, ALL_NETWORKS, *(f"{n} ({c:,} site{'s' if c != 1 else ''})" for n, c in nets))


def option_network(label: str, graph: RoadGraph) -> str | None:
    """The network named by a dropdown entry (None for the prompt, ``""`` for "All networks"). ValueError for an
    entry the dropdown does not have (a client can send anything)."""
    if label == ADD_PROMPT:
        return None
    if label == ALL_NETWORKS:
        return ""
    for n, c in network_counts(graph).items():
        if label in (n, f"{n} ({c:,} site{'s' if c != 1 else ''})"):
            return n
    raise ValueError(f"unknown network choice {label!r}")


def split_names(text) -> list[str]:
    """The names of a comma-separated list (stripped, empty ones dropped, first occurrence kept)."""
    if not isinstance(text, str):
        raise ValueError(f"networks: {text!r} is not text")
    return list(dict.fromkeys(p.strip() for p in text.split(",") if p.strip()))


def parse_networks(text, graph: RoadGraph) -> tuple[str, ...]:
    """The graph's network names meant by the comma-separated ``text`` (``()`` for none: every network).
    ValueError naming close matches for a name of no network (:func:`~vega_core.planners.charger_filter.
    match_networks`)."""
    from vega_core.planners.charger_filter import match_networks

    names = split_names(text)
    if not names:
        return ()
    hit = match_networks(graph, names)
    order = list(network_counts(graph))
    return tuple(sorted(hit, key=lambda n: order.index(n) if n in order else len(order)))


def with_network(text, name: str) -> str:
    """``text`` (a comma-separated list) with ``name`` added at its end (unchanged when already there)."""
    names = split_names(text if isinstance(text, str) else "")
    if name.casefold() not in {n.casefold() for n in names}:
        names.append(name)
    return ", ".join(names)


def charger_options(graph: RoadGraph, text, exclude: bool, min_kw: float) -> dict:
    """PlanOptions keywords of the filter: ``networks`` (None: every network) or ``exclude_networks``, and
    ``min_kw``. ValueError for an unknown network or a bad power."""
    nets = parse_networks(text, graph)
    kw = float(min_kw)
    if not np.isfinite(kw) or kw < 0:
        raise ValueError(f"minimum site power: {min_kw!r} is not a power >= 0 kW")
    if exclude:
        return {"networks": None, "exclude_networks": nets, "min_kw": kw}
    return {"networks": nets or None, "exclude_networks": (), "min_kw": kw}


def sites_passing(graph: RoadGraph, networks: tuple[str, ...] | None, exclude: tuple[str, ...] = (),
                  min_kw: float = 0.0) -> np.ndarray:
    """(C,) bool: the charging sites the network and power filters keep (the car's plugs aside, which the plan
    checks too: see :mod:`vega_core.planners.charger_filter`)."""
    c = int(graph.charger_node.size)
    nets = graph.charger_network if len(graph.charger_network) == c else [""] * c
    keep = np.ones(c, bool)
    if networks is not None:
        keep &= np.fromiter((n in networks for n in nets), bool, count=c)
    if exclude:
        keep &= ~np.fromiter((n in exclude for n in nets), bool, count=c)
    if min_kw > 0:
        keep &= np.asarray(graph.charger_kw, np.float64) >= float(min_kw)
    return keep


def filter_summary(graph: RoadGraph, opts: dict) -> str:
    """One line under the filter: how many sites it keeps, e.g. ``"1,240 of 6,071 sites (Ionity, Fastned;
    >= 150 kW)"``."""
    keep = sites_passing(graph, opts.get("networks"), tuple(opts.get("exclude_networks") or ()),
                         float(opts.get("min_kw") or 0.0))
    parts = []
    if opts.get("networks"):
        parts.append(", ".join(opts["networks"]))
    elif opts.get("exclude_networks"):
        parts.append("not " + ", ".join(opts["exclude_networks"]))
    else:
        parts.append(f"all {len(network_counts(graph))} networks" if network_counts(graph) else "every site")
    if opts.get("min_kw"):
        parts.append(f"≥ {opts['min_kw']:g} kW")
    n = int(keep.sum())
    warn = " **none left: the plan cannot charge**" if n == 0 and keep.size else ""
    return f"{n:,} of {keep.size:,} sites ({'; '.join(parts)}){warn}"


class ChargerSettings:
    """The charger filter of one tab (mixed into :class:`~vega_viz.session.ExplorerSession`)."""

    def charger_options(self) -> dict:
        """PlanOptions keywords of the tab's filter (its networks box as it stands, the last good min kW).
        ValueError saying what is wrong (the Plan is then refused with that message)."""
        p = self.panels
        if p.networks_text is None:
            return {}
        try:
            return charger_options(self.app.graph, p.networks_text.value, bool(p.networks_exclude.value),
                                   float(p.good.get("min_kw", 0.0)))
        except ValueError as exc:
            raise ValueError(f"charging networks: {exc}") from None

    def on_network_pick(self, value) -> bool:
        """An entry of "add a network" was chosen: the network joins the list ("All networks" clears it)."""
        p = self.panels
        try:
            name = option_network(value if isinstance(value, str) else repr(value), self.app.graph)
        except ValueError as exc:
            self.notify("Networks", str(exc), error=True)
            name = None
        if p.network_pick.value != ADD_PROMPT:
            p.network_pick.value = ADD_PROMPT
        if name is None:
            return False
        text = "" if name == "" else with_network(p.networks_text.value, name)
        if p.networks_text.value != text:
            p.networks_text.value = text
        return self.on_networks_text(text)

    def on_networks_text(self, text) -> bool:
        """The networks box changed: checked against the graph's networks. An unknown name (or one half typed) is
        reported under the box, with the close matches, and the box keeps the text to fix it; Plan refuses it
        with that message until then (no notification per keystroke)."""
        p = self.panels
        text = text if isinstance(text, str) else ""
        if p.networks_text.value != text:
            p.networks_text.value = text
        try:
            opts = charger_options(self.app.graph, text, bool(p.networks_exclude.value),
                                   float(p.good.get("min_kw", 0.0)))
        except ValueError as exc:
            p.networks_info.content = f"**Not applied**: {short_error(exc)}"
            self.settings_changed()
            return False
        p.good["networks"] = str(text)
        p.networks_info.content = filter_summary(self.app.graph, opts)
        self.settings_changed()
        return True

    def on_networks_exclude(self, on: bool) -> bool:
        """"Avoid these networks" ticked or not: the list is the networks to use, or those to avoid."""
        return self.on_networks_text(self.panels.networks_text.value)

    def show_filter_summary(self) -> None:
        """Refresh the line under the filter (after the min kW box changed)."""
        p = self.panels
        if p.networks_info is None:
            return
        try:
            p.networks_info.content = filter_summary(self.app.graph, self.charger_options())
        except ValueError as exc:
            p.networks_info.content = f"**Not applied**: {short_error(exc)}"


def short_error(exc: Exception) -> str:
    """The filter's error as the line under the box shows it: without the CLI flag and the list of every network
    (the dropdown has them), e.g. ``unknown charging network 'Ionty' on the fr graph: did you mean Ionity?``."""
    msg = str(exc).replace(" (--networks)", "").replace(" (--exclude-networks)", "")
    head, sep, _ = msg.partition(" its networks are ")
    return head.rstrip(": ") if sep else msg


__all__ = ["ADD_PROMPT", "ALL_NETWORKS", "ChargerSettings", "charger_options", "filter_summary", "network_counts",
           "network_options", "option_network", "parse_networks", "short_error", "sites_passing", "split_names",
           "with_network"]
