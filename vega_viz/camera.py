"""The tab's camera and view: zoom-dependent pick tolerance, framing the routes (north-up map or the 3D side
view with the SoC ribbon), centring on a point, and what follows a camera move (markers keep their size on
screen, routes and stop labels by zoom, the basemap's and the charging sites' level of detail).

:class:`CameraView` is that part of :class:`~vega_viz.session.ExplorerSession` (a mixin).
"""

from __future__ import annotations

import os
import time

import numpy as np


class CameraView:
    """Camera and view of one tab (mixed into :class:`~vega_viz.session.ExplorerSession`)."""

    def pick_tolerance_units(self) -> float:
        """How close (scene units) a click must be to a route or charger to pick it: ~12 px at the current zoom."""
        return 0.016 * self.camera_distance()

    def camera_distance(self) -> float:
        """The tab camera's distance to its look-at point, scene units (80, an overview, without a client)."""
        cam = getattr(self.client, "camera", None)
        try:
            d = float(np.linalg.norm(np.asarray(cam.position, float) - np.asarray(cam.look_at, float)))
        except (AttributeError, AssertionError, TypeError, ValueError):  # (no camera state yet)
            return 80.0
        return d if np.isfinite(d) and d > 0 else 80.0

    def focus_camera(self, xy: np.ndarray, distance: float | None = None) -> None:
        """Centre the tab's camera on scene point ``xy`` (north up; no-op without a client)."""
        if self.client is None or os.environ.get("VEGA_VIZ_NO_FRAME"):
            return
        d = float(distance) if distance else min(self.camera_distance(), 25.0)
        target = np.array([xy[0], xy[1], 0.0])
        with self._atomic():
            self.client.camera.up = (0.0, 0.0, 1.0)
            self.client.camera.position = tuple(target + view_offset(d, self.view_3d, self._side()))
            self.client.camera.look_at = tuple(target)

    def set_view_3d(self, on: bool) -> None:
        """Switch between the north-up map (default) and the 3D side view with the SoC ribbon."""
        self.view_3d = bool(on)
        if self.panels.view3d is not None and bool(self.panels.view3d.value) != self.view_3d:
            self.panels.view3d.value = self.view_3d
        with self._atomic():
            self._draw_selected()
            self.set_time(self.panels.time_h())
            self.frame_routes()

    def on_camera(self, distance: float | None = None) -> None:
        """The tab's camera moved: markers keep their size on screen, stop labels thin out by zoom."""
        until, aspect = self._reframe
        if distance is None and time.monotonic() < until and abs(self._camera_fov()[1] - aspect) > 0.03 * aspect:
            self._reframe = (0.0, 0.0)
            self.frame_routes()
            return
        d = self.camera_distance() if distance is None else float(distance)
        if self.geography is not None:
            self.geography.update(d)
        if getattr(self, "network_view", None) is not None:  # the overview's network or the full one
            self.network_view.update(d)
        if getattr(self, "charger_view", None) is not None:  # dot sizes; thinned or every site
            self.charger_view.update(d, float(np.degrees(self._camera_fov()[0])))
        if self.geoms and self._route_level(d) != self._route_tol:  # zoomed by 2x: the routes at that detail
            with self._atomic():
                self._draw_routes(distance=d)
        with self._atomic():
            if self._rescale_markers(d):
                self._draw_stop_points()
                self._label_stops()

    def _rescale_markers(self, distance: float) -> bool:
        """Markers (start, goal, vehicle) sized for a camera ``distance`` units away (constant on screen); False
        (nothing sent) when their size is within 15 % of that already."""
        scale = float(np.clip(distance / 80.0, 0.02, 3.0))
        if abs(scale - self._marker_scale) / self._marker_scale < 0.15:
            return False
        self._marker_scale = scale
        with self._atomic():
            for h in self._markers.values():
                try:
                    h.scale = (scale, scale, scale)
                except Exception:  # noqa: BLE001 - a node removed meanwhile
                    pass
        return True

    def _side(self) -> np.ndarray:
        """The horizontal unit vector towards a 3D camera: perpendicular to the trip's main direction, on its
        southern side (so north stays up-ish)."""
        return self._view_side()[1] if self.geoms else np.array([0.0, -1.0])

    def _view_side(self) -> tuple[np.ndarray, np.ndarray]:
        """(axis, side): the trip's main direction and the horizontal unit vector towards the camera
        (perpendicular to it, on the southern side)."""
        d = self.geoms[next(iter(self.geoms))].xy
        axis = d[-1] - d[0]
        axis = axis / np.linalg.norm(axis) if np.linalg.norm(axis) > 1e-9 else np.array([1.0, 0.0])
        side = np.array([axis[1], -axis[0]])
        if side[1] > 0 or (abs(side[1]) < 1e-9 and side[0] < 0):
            side = -side
        return axis, side

    def camera_pose(self) -> tuple[np.ndarray, np.ndarray] | None:
        """(position, look_at) that frames every route.

        Map view (default): straight down, north up, far enough that the routes' bounding box (plus a margin)
        fits the canvas. 3D view: across the trip's main direction from the southern side, tilted 40°, so the
        SoC ribbon reads well."""
        if not self.geoms:
            return None
        pts = np.vstack([g.xy for g in self.geoms.values()])
        lo, hi = pts.min(axis=0), pts.max(axis=0)
        mid = (lo + hi) / 2.0
        if not self.view_3d:
            fov, aspect = self._camera_fov()
            half = np.tan(fov / 2.0)
            span_x, span_y = (hi - lo) * 1.3 + 4.0  # room for the start and goal labels at the ends
            dist = max(span_y / (2.0 * half), span_x / (2.0 * half * aspect), 8.0)
            target = np.array([mid[0], mid[1], 0.0])
            return target + view_offset(dist, False, self._side()), target
        mid3 = np.append(mid, 2.0)
        side = self._side()
        dist = max(float(np.linalg.norm(hi - lo)) * 0.85, 18.0)
        right = np.array([-side[1], side[0]])  # screen-right when looking along -side
        target = mid3 + np.append(right * 0.22 * dist, 0.0)
        return target + view_offset(dist, True, side), target

    def _camera_fov(self) -> tuple[float, float]:
        """(vertical field of view, rad; width / height) of the tab's canvas (viser's defaults without one).

        While the route panel is hidden, and after it opened until the tab reports its narrower canvas, the aspect
        is the one the canvas has with the panel (it docks left and narrows the canvas by its width)."""
        from vega_viz.panels import ROUTE_PANEL_WIDTH_PX

        cam = getattr(self.client, "camera", None)
        try:
            fov, aspect = float(cam.fov), float(cam.aspect)
            rp = self.panels.route_panel
            w, h = float(cam.image_width), float(cam.image_height)
            wide = getattr(self.panels, "wide_canvas_w", None)
            if rp is not None and ((not rp.visible and self.geoms) or (rp.visible and wide is not None
                                                                        and w >= wide - 0.5)):
                if w > ROUTE_PANEL_WIDTH_PX + 200 and h > 0:
                    aspect = (w - ROUTE_PANEL_WIDTH_PX) / h
        except (AttributeError, AssertionError, TypeError, ValueError):  # (no camera state yet)
            return 1.3, 1.4
        ok = np.isfinite(fov) and 0.1 < fov < 3.0 and np.isfinite(aspect) and 0.2 < aspect < 6.0
        return (fov, aspect) if ok else (1.3, 1.4)

    def frame_routes(self) -> None:
        """Move this tab's camera to :meth:`camera_pose` (no-op without a browser client). The up vector
        stays +z, so the view never turns upside down."""
        pose = self.camera_pose()
        if pose is None or self.client is None or os.environ.get("VEGA_VIZ_NO_FRAME"):
            return
        with self._atomic():
            self.client.camera.up = (0.0, 0.0, 1.0)
            self.client.camera.position = tuple(pose[0])  # position first: it drags look_at along
            self.client.camera.look_at = tuple(pose[1])
        # the route panel appearing narrows the canvas a moment later: frame again when the canvas changes
        self._reframe = (time.monotonic() + 10.0, self._camera_fov()[1])
        self.on_camera(float(np.linalg.norm(pose[0] - pose[1])))


def view_offset(dist: float, view_3d: bool, side: np.ndarray) -> np.ndarray:
    """Camera position relative to its look-at point at distance ``dist``: straight down with north up (a
    slight southern tilt keeps the orbit controls' +z up well defined), or 40° up from the ``side``."""
    if not view_3d:
        return np.array([0.0, -0.02 * dist, dist])
    return np.append(side * dist * np.cos(np.radians(40)), dist * np.sin(np.radians(40)))


__all__ = ["CameraView", "view_offset"]
