"""A user's own vehicle in one file, and every capability of the toolkit run on it.

``examples/light_quad.toml`` is a vehicle file (``quadadrc vehicle`` prints the template with
every field and its unit). This script reads it and runs, on that vehicle: the trim and
linearisation at hover with the loops' margins (checking the trimmed lift against m g / 4),
a tuning from specifications (settling time and phase margin per channel), Case 1 with the
default and the tuned controller, the Lyapunov check of the adaptive laws over the vehicle's
own mass range, a small campaign over its payload, and the generated C of the controller step.
From the CLI the same file goes everywhere with ``--vehicle``::

    quadadrc vehicle --vehicle examples/light_quad.toml
    quadadrc simulate --case 1 --controller ladrc --vehicle examples/light_quad.toml --out out
    quadadrc linearize --controller ladrc --vehicle examples/light_quad.toml
    quadadrc tune --settling-time 2 --channels z,phi,theta --vehicle examples/light_quad.toml

Run it: ``python examples/custom_vehicle.py [--out DIR]`` (about 10 s).
"""

from __future__ import annotations

import argparse
import math
import tempfile
from pathlib import Path

import numpy as np

import quadadrc
from quadadrc.analysis.linear import analyse, linear_model
from quadadrc.analysis.spec_tuning import tune_from_specs
from quadadrc.model.vehicle_file import load_vehicle
from quadadrc.outdir import OutputDir
from quadadrc.sim.codegen import generate

HERE = Path(__file__).resolve().parent


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=None, help="folder for the generated C (default: a "
                                                "temporary one)")
    a = ap.parse_args()
    v = load_vehicle(HERE / "light_quad.toml")
    print(f"vehicle: {v.vehicle_mass:g} kg frame + {v.load_mass:g} kg payload "
          f"(at most {v.max_load:g} kg), arm {v.arm:g} m, Ix {v.Ix:g} kg m^2, "
          f"lift_max {v.lift_max:g} N")

    # Trim and linearise at hover: the lifts must carry the weight, m g / 4 each.
    lm = linear_model("ladrc", "hover", vehicle=v, mass=v.total_mass)
    lifts = lm.trim.lifts
    assert np.allclose(lifts, v.total_mass * v.g / 4.0, rtol=1e-9), lifts
    res = analyse("ladrc", "hover", vehicle=v, mass=v.total_mass)
    assert res.stable
    print(f"hover: lifts {lifts[0]:.4f} N each (m g / 4 = {v.total_mass * v.g / 4:.4f} N); "
          "phase margins " + ", ".join(f"{ch} {c.phase_margin_deg:.1f}"
                                      for ch, c in res.channels.items()) + " deg")

    # Tune from specifications for this vehicle (the default bandwidths are the paper's).
    specs = {ch: {"settling_time": 1.5, "phase_margin_deg": 45.0} for ch in ("z", "phi", "theta")}
    t = tune_from_specs(specs, "ladrc", check=False, vehicle=v)
    tuned = {"tuning": t}            # what --tuning FILE gives from the CLI
    for ch in specs:
        assert abs(t.linear_pm_deg[ch] - 45.0) < 1.0, t.linear_pm_deg
    print("tuned: " + ", ".join(f"{ch} w0 {d.w0:.3g} wc {d.wc:.3g} b0 {d.b0:.3g}"
                                for ch, d in t.channels.items()))

    # Case 1 (steps of 6 m, 45, 35, 55 deg) on this vehicle: default and tuned LADRC. The
    # large steps drive the rotors to lift_max, so Case 1 settles as the saturation allows,
    # not as the linear design for small steps at hover says.
    for label, kw in (("default", {}), ("tuned", tuned)):
        r = quadadrc.simulate(1, "ladrc", vehicle=v, **kw)
        assert r.ok, r.status
        m = r.metrics
        print(f"Case 1, ladrc {label}: settling z {m['z']['settling_time']:.2f} s, "
              f"phi {m['phi']['settling_time']:.2f} s; overshoot phi {m['phi']['overshoot']:.2f} %"
              f"; peak lift {m['peak_lift']:.2f} N of {v.lift_max:g}")

    # The adaptive laws' Lyapunov claim over this vehicle's own masses (frame to full load).
    ly = quadadrc.lyapunov("exact-observer", samples=1000, vehicle=v)
    lo, hi = ly["region"]["mass_estimate_kg"]
    assert math.isclose(lo, v.vehicle_mass) and math.isclose(hi, v.vehicle_mass + v.max_load)
    assert ly["fraction_claim_holds"] == 1.0, ly["worst"]
    print(f"lyapunov (exact observer): claim holds on {100 * ly['fraction_claim_holds']:.1f} % "
          f"of {ly['samples']} samples, true mass {lo:g}-{hi:g} kg")

    # A campaign over the payload, on this vehicle.
    run = quadadrc.campaign({"name": "light", "controller": "ladrc",
                             "fixed": {"vehicle": v, "t_final": 5.0},
                             "grid": {"load_mass": [0.0, 0.4, 0.8]}}, workers=1)
    assert [r["status"] for r in run.rows] == ["ok"] * 3
    iae = [r["metrics"]["z"]["iae"] for r in run.rows]
    print("campaign over the payload 0, 0.4, 0.8 kg: z IAE " + ", ".join(f"{x:.3f}" for x in iae)
          + " m s")

    # The controller's discrete step as C, with this vehicle's numbers in it.
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(a.out or tmp) / "codegen_light_quad"
        info = generate("ladrc", OutputDir(out), 0.002, vehicle=v, **tuned)
        assert all(Path(f).exists() for f in info["files"])
        print(f"codegen: {len(info['files'])} files, {info['n_instructions']} operations a step")
    print("done")


if __name__ == "__main__":
    main()
