"""Load a generated rig log, run the momentum observer on it and plot Fz against the load cell.

    aerobat generate --grid f=3:wind=1:pitch=0 --seconds 0.5 --out logs
    python observer/python/examples/observe_log.py logs/cond_000.csv --out fz.png

Prints the observer's RMSE against the synthetic truth (when the log has it) and, if
matplotlib is installed, writes the plot (headless: the Agg backend is used when there is no
display). Without matplotlib it prints the numbers only.
"""

import argparse
import importlib
import importlib.util
import os
import sys

import numpy as np

import aerobat


def main() -> int:
    parser = argparse.ArgumentParser(description="Observe a rig log and plot Fz against the load cell.")
    parser.add_argument("log", help="a rig log (CSV), e.g. from `aerobat generate`")
    parser.add_argument("--out", default="fz.png", help="the plot (PNG or SVG)")
    parser.add_argument("--gain", type=float, default=500.0, help="observer gain K (rad/s)")
    args = parser.parse_args()

    log = aerobat.read_log(args.log)
    est = aerobat.observe(log, mode="loadcell", gain=args.gain)
    t, fz = est["t"], est["fz"]
    # The load cell reads the wrench the robot exerts on it, in the body frame. Rotated to the
    # world and with the robot's weight added, it is the aerodynamic force plus the inertial
    # forces of the flapping wings, which the observer removes.
    robot = aerobat.Model("aerobat")
    lc = [log["lc_fx"], log["lc_fy"], log["lc_fz"]]
    lc_world_z = log["r20"] * lc[0] + log["r21"] * lc[1] + log["r22"] * lc[2]
    raw_fz = lc_world_z + robot.total_mass * robot.g
    print(f"{args.log}: {t.size} samples, {t[-1] - t[0]:.3f} s")
    print(f"observer Fz: mean {fz.mean():+.4f} N, RMS {np.sqrt(np.mean(fz**2)):.4f} N")
    print(f"load cell + weight, world z: mean {raw_fz.mean():+.4f} N, RMS {np.sqrt(np.mean(raw_fz**2)):.4f} N")
    if "aero_fz" in log:
        warm = t >= t[0] + 0.05
        for name, f in (("observer", fz), ("load cell + weight", raw_fz)):
            err = f[warm] - log["aero_fz"][warm]
            print(f"{name} vs truth after 0.05 s: RMSE Fz {np.sqrt(np.mean(err**2)):.5f} N")

    if importlib.util.find_spec("matplotlib") is None:
        print("matplotlib is not installed; skipping the plot")
        return 0
    matplotlib = importlib.import_module("matplotlib")
    if "MPLBACKEND" not in os.environ and not os.environ.get("DISPLAY"):
        matplotlib.use("Agg")
    plt = importlib.import_module("matplotlib.pyplot")
    fig, ax = plt.subplots(figsize=(8, 3.5))
    ax.plot(t, raw_fz, color="0.6", lw=0.8, label="load cell + weight (wing inertia included)")
    if "aero_fz" in log:
        ax.plot(t, log["aero_fz"], color="black", lw=1.2, label="truth (aerodynamic)")
    ax.plot(t, fz, color="tab:cyan", lw=1.2, label="observer (load cell as input)")
    ax.set_xlabel("t (s)")
    ax.set_ylabel("Fz (N)")
    ax.legend(loc="upper right", fontsize=8)
    fig.tight_layout()
    fig.savefig(args.out)
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
