"""Draw the figures the README and MODEL.md show, into docs/images (run from the repository root):

    python docs/figures.py

Each is what a command writes, on the presets: the body frames, the cutting cycle's loads and dynamics, the plan
of arch-5x4, and the lacing study (which runs the study on a local Dask cluster).
"""

from __future__ import annotations

import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

import roadheader as rh
from roadheader.viz.bodies import figure_bodies

IMAGES = Path(__file__).resolve().parent / "images"


def main() -> None:
    m = rh.load_machine("transverse-72")
    res = rh.forward(m, {"H": 0.0, "l_Y": 1950.0, "l_S": 1600.0})
    figure_bodies(res.links, m.dynamics, title="transverse-72 at l_Y = 1950 mm, l_S = 1600 mm: body frames and "
                  "centres of mass").savefig(IMAGES / "bodies.png", dpi=110)
    with tempfile.TemporaryDirectory() as tmp:
        run = [sys.executable, "-m", "roadheader"]
        subprocess.run(run + ["loads", "-m", "transverse-72", "-s", "cutting-cycle", "-r", "sandstone-60",
                              "--format", "parquet", "-o", f"{tmp}/loads"], check=True)
        subprocess.run(run + ["dynamics", "-m", "transverse-72", "-s", "cutting-cycle", "-r", "sandstone-60",
                              "-o", f"{tmp}/dynamics.parquet"], check=True)
        subprocess.run(run + ["sweep", "lacing-72", "-o", f"{tmp}/sweep"], check=True)
        subprocess.run(run + ["plan", "-m", "transverse-72", "--section", "arch-5x4", "-o", f"{tmp}/plan"], check=True)
        for src, name in ((f"{tmp}/loads/loads_torque_power.png", "loads_torque_power.png"),
                          (f"{tmp}/loads/loads_depth_force.png", "loads_depth_force.png"),
                          (f"{tmp}/loads/loads_face.png", "loads_face.png"),
                          (f"{tmp}/loads/loads_lacing.png", "loads_lacing.png"),
                          (f"{tmp}/dynamics_forces.png", "dynamics_forces.png"),
                          (f"{tmp}/sweep/sweep.png", "sweep.png"), (f"{tmp}/sweep/pareto.png", "pareto.png"),
                          (f"{tmp}/plan/plan_face.png", "plan_face.png"),
                          (f"{tmp}/plan/plan_motion.png", "plan_motion.png")):
            shutil.copy(src, IMAGES / name)


if __name__ == "__main__":
    main()
