"""Flight planning: camera poses and times of a mesh-grid or Y survey over an area.

Local coordinates: x east, y north, z up, ground at z = 0. A heading ψ is the azimuth of the
direction of flight (0 = north, 90 = east); the camera looks forward and down, tilted by
``camera_angle`` from the vertical (0 = nadir). Poses are world→camera in the OpenCV convention
(x right, y down, z along the view), so the top of each image is the forward direction.

Patterns (as in the seed's survey): ``grid`` flies north–south lines alternately north and south,
then east–west lines alternately east and west (four headings); ``y`` flies parallel lines at
each of the headings north, south-east and south-west (0°, 120°, 240°). Line spacing comes from
the side overlap and the spacing along a line from the front overlap, both measured on flat ground
through the image centre of the given sensor.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..cameras import Sensor
from ..errors import InputError


@dataclass
class Flight:
    """Planned camera poses (of the rig's main camera) and times.

    ``R`` (N, 3, 3) and ``t`` (N, 3) are world→camera; ``times`` (N,) are seconds since the start;
    ``heading`` (N,) degrees; ``line`` (N,) the flight-line index of each pose.
    """

    R: np.ndarray
    t: np.ndarray
    times: np.ndarray
    heading: np.ndarray
    line: np.ndarray
    pattern: str
    altitude: float
    camera_angle: float
    front_spacing: float
    side_spacing: float

    @property
    def centers(self) -> np.ndarray:
        """Camera centres (N, 3), ``−Rᵀ t``."""
        return -np.einsum("nji,nj->ni", self.R, self.t)

    def __len__(self) -> int:
        return len(self.times)


def camera_rotation(heading_deg: float, tilt_deg: float) -> np.ndarray:
    """World→camera rotation of a camera flying at ``heading_deg``, tilted forward from nadir."""
    psi, a = math.radians(heading_deg), math.radians(tilt_deg)
    x = np.array([math.cos(psi), -math.sin(psi), 0.0])
    z = np.array([math.sin(psi) * math.sin(a), math.cos(psi) * math.sin(a), -math.cos(a)])
    y = np.cross(z, x)
    return np.array([x, y, z])


def footprint(sensor: Sensor, R: np.ndarray, t: np.ndarray, ground_z: float = 0.0) -> np.ndarray:
    """Corners (4, 3) where the image corners' rays meet the plane z = ``ground_z`` (pinhole).

    Corner order: top-left, top-right, bottom-right, bottom-left (pixel edges −0.5 … size − 0.5).
    Rays not reaching the ground give NaN.
    """
    c = -R.T @ t
    out = np.full((4, 3), np.nan)
    w, h = sensor.width - 0.5, sensor.height - 0.5
    for i, (u, v) in enumerate(((-0.5, -0.5), (w, -0.5), (w, h), (-0.5, h))):
        d = R.T @ np.array([(u - sensor.cx) / sensor.fx, (v - sensor.cy) / sensor.fy, 1.0])
        if d[2] < -1e-9:
            s = (ground_z - c[2]) / d[2]
            out[i] = c + s * d
    return out


def spacings(sensor: Sensor, altitude: float, camera_angle: float, front_overlap: float,
             side_overlap: float) -> tuple[float, float, float, float]:
    """``(front_spacing, side_spacing, along_length, across_width)`` in metres on flat ground.

    ``along_length`` is the footprint's length through the image centre column, ``across_width``
    its width through the principal point.
    """
    a = math.radians(camera_angle)
    half_v = math.atan(sensor.height / 2 / sensor.fy)
    if a + half_v >= math.radians(89.0):
        raise InputError(f"camera angle {camera_angle}° sees the horizon",
                         fix=f"use a camera angle below {89 - math.degrees(half_v):.0f}°")
    along = altitude * (math.tan(a + half_v) - math.tan(a - half_v))
    across = 2 * altitude / math.cos(a) * (sensor.width / 2 / sensor.fx)
    return (1 - front_overlap) * along, (1 - side_overlap) * across, along, across


def flight(area: tuple[float, float, float, float], pattern: str = "grid", altitude: float = 60.0,
           camera_angle: float = 30.0, front_overlap: float = 0.8, side_overlap: float = 0.7,
           sensor: Sensor | None = None, speed: float = 6.0, turn_s: float = 8.0,
           ground_z: float = 0.0) -> Flight:
    """Plan a survey over ``area = (xmin, ymin, xmax, ymax)``.

    Parameters
    ----------
    area : rectangle to cover, local metres
    pattern : "grid" (four headings) or "y" (north, south-east, south-west)
    altitude : flying height above the ground, m
    camera_angle : tilt of the camera from the vertical, degrees
    front_overlap, side_overlap : fractions of the footprint shared along and across track
    sensor : the camera whose footprint sets the spacing (default: the thermal camera)
    speed : ground speed, m/s; ``turn_s`` : time for each turn between lines
    """
    if sensor is None:
        from .sensor import thermal_sensor

        sensor = thermal_sensor()
    if not (0.0 <= front_overlap < 1.0 and 0.0 <= side_overlap < 1.0):
        raise InputError("overlaps must lie in [0, 1)", fix="give e.g. --front-overlap 0.8")
    if altitude <= 0:
        raise InputError("altitude must be positive", fix="give e.g. --altitude 60")
    front, side, along, _ = spacings(sensor, altitude, camera_angle, front_overlap, side_overlap)
    ahead = altitude * math.tan(math.radians(camera_angle))
    x0, y0, x1, y1 = area
    corners = np.array([[x0, y0], [x1, y0], [x1, y1], [x0, y1]], float)
    if pattern == "grid":
        groups = [((0.0, 180.0)), ((90.0, 270.0))]
    elif pattern == "y":
        groups = [(0.0,), (120.0,), (240.0,)]
    else:
        raise InputError(f"unknown flight pattern {pattern!r}", fix="use grid or y")
    Rs, ts, times, heads, lines = [], [], [], [], []
    clock = 0.0
    last: np.ndarray | None = None
    line_no = 0
    for group in groups:
        psi0 = math.radians(group[0])
        fwd = np.array([math.sin(psi0), math.cos(psi0)])
        right = np.array([math.cos(psi0), -math.sin(psi0)])
        a = corners @ fwd
        c = corners @ right
        n_lines = max(1, math.ceil((c.max() - c.min()) / side) + 1)
        c_pos = 0.5 * (c.min() + c.max()) + (np.arange(n_lines) - (n_lines - 1) / 2) * side
        n_along = max(1, math.ceil((a.max() - a.min()) / front) + 1)
        a_pos = 0.5 * (a.min() + a.max()) + (np.arange(n_along) - (n_along - 1) / 2) * front
        for i, cp in enumerate(c_pos):
            heading = group[i % len(group)]
            rev = heading != group[0]
            order = a_pos[::-1] if rev else a_pos
            sign = -1.0 if rev else 1.0
            R = camera_rotation(heading, camera_angle)
            for ap in order:
                g = ap * fwd + cp * right  # ground point of the principal ray
                cxy = g - sign * ahead * fwd
                centre = np.array([cxy[0], cxy[1], ground_z + altitude])
                if last is not None:
                    step = float(np.linalg.norm(centre - last))
                    clock += step / speed + (turn_s if lines and lines[-1] != line_no else 0.0)
                last = centre
                Rs.append(R)
                ts.append(-R @ centre)
                times.append(clock)
                heads.append(heading)
                lines.append(line_no)
            line_no += 1
    return Flight(R=np.array(Rs), t=np.array(ts), times=np.array(times),
                  heading=np.array(heads), line=np.array(lines), pattern=pattern,
                  altitude=altitude, camera_angle=camera_angle, front_spacing=front,
                  side_spacing=side)
