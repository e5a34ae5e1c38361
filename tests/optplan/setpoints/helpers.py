"""Trajectories for the setpoint tests: rest-to-rest segments of degree 7 through given points."""

from __future__ import annotations

import socket

import numpy as np

from optplan.trajectory import Trajectory

# smooth step s(tau) with zero velocity, acceleration and jerk at both ends
_STEP = np.array([0.0, 0.0, 0.0, 0.0, 35.0, -84.0, 70.0, -20.0])


def rest_to_rest(points, durations) -> Trajectory:
    """A trajectory through ``points`` (ENU, m) that stops at each one; segment ``i`` lasts ``durations[i]`` s."""
    pts = np.asarray(points, dtype=float)
    coeffs = []
    for i in range(len(durations)):
        c = np.outer(pts[i + 1] - pts[i], _STEP)
        c[:, 0] += pts[i]
        coeffs.append(c)
    return Trajectory(np.asarray(durations, dtype=float), np.array(coeffs))


def line(duration: float = 3.0) -> Trajectory:
    """A gentle 2.5 m rest-to-rest move to the north-east, climbing 0.5 m."""
    return rest_to_rest([[0.0, 0.0, 1.5], [2.0, 1.5, 2.0]], [duration])


def dogleg() -> Trajectory:
    """East, then north (a stop and a 90 degree turn at the corner), inside px4-default limits."""
    return rest_to_rest([[0.0, 0.0, 1.5], [4.0, 3.0, 2.0], [4.0, 8.0, 2.0]], [4.5, 5.0])


def free_udp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def open_scene(folder) -> str:
    """A scene file without obstacles around the origin (x, y in -5..5 m, z in 0..5 m), for the CLI's checks of
    what is sent; returns its path."""
    path = folder / "open.yaml"
    path.write_text("name: open\ndimension: 3\nbounds: {min: [-5, -5, 0], max: [5, 5, 5]}\nstart: [0, 0, 1]\n"
                    "goal: [1, 0, 1]\nclearance: 0.3\nobstacles: []\n")
    return str(path)
