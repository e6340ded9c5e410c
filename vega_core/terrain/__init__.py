"""Terrain: elevation from real DEM grids (:mod:`.dem`) and the terrain profile of every graph edge
(:mod:`.profile`). Physics (grade energy) lives in :mod:`vega_core.energy`; this package only provides data."""

from vega_core.terrain.dem import GRID_SPECS, DemStack, Grid, GridSpec, dem_identity, elevation_m, load_dem
from vega_core.terrain.profile import MAX_SEG_KM, TerrainProfile, add_terrain, edge_profiles

__all__ = ["GRID_SPECS", "MAX_SEG_KM", "DemStack", "Grid", "GridSpec", "TerrainProfile", "add_terrain",
           "dem_identity", "edge_profiles", "elevation_m", "load_dem"]
