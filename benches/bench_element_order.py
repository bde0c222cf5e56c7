"""Do quadratic triangles pay? Hub stiffness of a slender radial bar in plane stress against the
closed form (4EI/L)(1 + 3 r1/L + 3 r1^2/L^2), for linear (P1) and quadratic (P2) triangles.

Run: python benches/bench_element_order.py
Columns: element order, element size (mm), dofs, relative error of the hub stiffness, solve time.
"""

import math
import time

import numpy as np

from ctedesign.continuum.mesher import MeshSize, mesh_polygons
from ctedesign.continuum.plane_stress import PlaneStressModel

R1, R2, H, B, E, NU = 10.0, 41.0, 1.0, 10.0, 1800.0, 0.35


def bar_outline(arc_points: int = 9) -> np.ndarray:
    inner = [(R1 * math.cos(p), R1 * math.sin(p)) for p in np.linspace(math.asin(H / 2 / R1), -math.asin(H / 2 / R1), arc_points)]
    outer = [(R2 * math.cos(p), R2 * math.sin(p)) for p in np.linspace(-math.asin(H / 2 / R2), math.asin(H / 2 / R2), arc_points)]
    return np.array(inner + outer)


def main():
    length = R2 - R1
    exact = 4 * E * (B * H**3 / 12) / length * (1 + 3 * R1 / length + 3 * R1**2 / length**2)
    print(f"{'order':>5} {'size mm':>8} {'dofs':>7} {'error %':>9} {'time s':>7}")
    for order in (1, 2):
        for size in (0.5, 0.25, 0.125):
            points, triangles = mesh_polygons([bar_outline()], MeshSize(size, size, 1.0))
            start = time.perf_counter()
            model = PlaneStressModel(points, triangles, E, NU, B, hub_radius_mm=R1, clamp_radius_mm=R2, order=order)
            stiffness = model.linear(1e-4).torque_Nmm / 1e-4
            elapsed = time.perf_counter() - start
            print(f"{order:>5} {size:8.3f} {model.dofs:7d} {100 * (stiffness / exact - 1):9.3f} {elapsed:7.2f}")


if __name__ == "__main__":
    main()
