"""`python -m mpisph.calibration KIND JOB.toml --out DIR [options]`: the calibration runs of issue 3.

KIND is `isotropic` or `uniaxial` (compression of a porous box, `mpisph.calibration.compression`) or `tension`
(a bar pulled apart, `mpisph.calibration.tension`). JOB is a scene file with one box body of a Sirono material
(jobs/compression_isotropic.toml, jobs/compression_uniaxial.toml, jobs/tension_bar.toml); scene keys can be
overridden with --set like `python -m mpisph run`. Calibration keys that are not scene keys are options here
(defaults in --help). The run is serial. Writes into DIR: scene.toml (the resolved scene), KIND.csv (the time
series), KIND.png and summary.json; prints the summary.
"""
from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

KINDS = ("isotropic", "uniaxial", "tension")


def parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="python -m mpisph.calibration", description=__doc__.split("\n\n")[1])
    ap.add_argument("kind", choices=KINDS)
    ap.add_argument("job", help="scene file (TOML), or the name of a shipped scene in jobs/")
    ap.add_argument("--out", required=True, help="output folder")
    ap.add_argument("--set", dest="overrides", action="append", default=[], metavar="SECTION.KEY=VALUE",
                    help="override a scene key; repeatable")
    ap.add_argument("--max-steps", type=int, default=None, help="step limit (default scene.max_steps)")
    ap.add_argument("--record-every", type=int, default=1, help="record every N steps (default 1)")
    ap.add_argument("--strain-rate", type=float, default=None,
                    help="edot in 1/s (compression default: from --mach; tension default 300)")
    c = ap.add_argument_group("compression (isotropic, uniaxial)")
    c.add_argument("--mach", type=float, default=0.05,
                   help="fastest face speed / initial P-wave speed when --strain-rate is not given (default 0.05)")
    c.add_argument("--phi-end", type=float, default=0.57, help="stop at this interior filling factor (default 0.57)")
    c.add_argument("--p-end", type=float, default=math.inf, help="stop at this interior mean pressure, Pa (default inf)")
    c.add_argument("--interior-factor", type=float, default=1.0,
                   help="interior = farther than FACTOR x 2h from the box faces (default 1)")
    c.add_argument("--reference", default=None,
                   help="seed Table 1 CSV (default: the copy shipped in mpisph/data)")
    c.add_argument("--curve", default=None,
                   help="Table 1 curve to report the phi deviation against (default: the material's sigma_curve)")
    c.add_argument("--p-range", type=float, nargs=2, default=(1.0e2, 1.0e5), metavar=("LO", "HI"),
                   help="pressure band of the deviation, Pa (default 1e2 1e5)")
    t = ap.add_argument_group("tension")
    t.add_argument("--grip-layers", type=int, default=2, help="lattice layers per grip (default 2)")
    t.add_argument("--strain-end", type=float, default=0.3, help="stop at this engineering strain (default 0.3)")
    t.add_argument("--stop-drop", type=float, default=None,
                   help="stop once the stress falls below this fraction of its peak (default: run to separation)")
    return ap


def _compression(args, scene, out: Path) -> dict:
    from .compression import REFERENCE_CURVES, max_phi_deviation, read_table1, run_compression
    from ..csv_table import write_csv
    from .plots import plot_compression
    curves = read_table1(args.reference or REFERENCE_CURVES)
    mat = next(iter(m for m in scene["materials"].values() if m["eos"] == "sirono"))
    curve = args.curve or mat["sigma_curve"]
    if curve not in curves:
        raise ValueError(f"--curve {curve!r}: allowed {', '.join(curves)}")
    res = run_compression(scene, args.kind, strain_rate=args.strain_rate, mach=args.mach, phi_end=args.phi_end,
                          p_end=args.p_end, max_steps=args.max_steps or scene["scene"]["max_steps"],
                          record_every=args.record_every, interior_factor=args.interior_factor)
    phi, p = res.array("phi"), res.array("p_mean")
    stress = p if args.kind == "isotropic" else res.array("axial")
    comments = [f"{args.kind} compression, edot = {res.strain_rate:.6g} 1/s, {res.n_particles} particles, "
                f"material sigma_curve {mat['sigma_curve']} (pm {mat['pm']:g} Pa), limiter {mat['limiter']}",
                "interior means: phi = <rho>/rho_s, p_mean volume-weighted (Pa), axial = <p - S_zz>, "
                "deviatoric = <-S_zz> (Pa)"]
    write_csv(out / f"{args.kind}.csv", res.columns, comments)
    summary = {"kind": args.kind, "strain_rate": res.strain_rate, "n_particles": res.n_particles,
               "steps": res.steps, "phi_final": float(phi[-1]), "p_final": float(p[-1]),
               "safeguards": res.safeguards, "curve": curve}
    yielded = phi >= mat["phi0"] + 0.01
    rel = p[yielded] / res.array("sigma_of_mean_phi")[yielded] - 1.0
    summary["max_rel_dev_p_vs_sigma"] = float(abs(rel).max()) if rel.size else math.nan
    for name, params in curves.items():
        try:
            dev, at = max_phi_deviation(phi, stress, params, *args.p_range)
        except ValueError:
            dev, at = math.nan, math.nan
        summary[f"max_phi_dev_{name}"] = dev
        summary[f"max_phi_dev_{name}_at_Pa"] = at
    series = [(f"SPH interior {'p' if args.kind == 'isotropic' else 'axial p - S_zz'}", phi, stress)]
    if args.kind == "uniaxial":
        series.append(("SPH interior mean pressure p", phi, p))
        dev = res.array("deviatoric")
        y = res.array("y_of_mean_phi")
        summary["max_deviatoric_over_Y"] = float((dev / y)[yielded].max()) if yielded.any() else math.nan
        summary["min_deviatoric_over_Y"] = float((dev / y)[yielded].min()) if yielded.any() else math.nan
        summary["max_vm_over_Y_all_particles"] = float(res.array("vm_over_y_max").max())
    plot_compression(out / f"{args.kind}.png", series, curves, tuple(args.p_range),
                     title=f"{args.kind} compression, {res.n_particles} particles, edot {res.strain_rate:.3g}/s, "
                           f"limiter {mat['limiter']}")
    return summary


def _tension(args, scene, out: Path) -> dict:
    from ..csv_table import write_csv
    from .plots import plot_tension
    from .tension import run_tension
    res = run_tension(scene, strain_rate=args.strain_rate or 300.0, grip_layers=args.grip_layers,
                      strain_end=args.strain_end, stop_drop=args.stop_drop,
                      max_steps=args.max_steps or scene["scene"]["max_steps"], record_every=args.record_every)
    pred = res.prediction
    write_csv(out / "tension.csv", res.columns,
              [f"tension bar, edot = {res.strain_rate:g} 1/s, {res.n_particles} particles, phi0 = {res.phi0:.6g}",
               f"|T(phi0)| = {pred['T_abs']:.6g} Pa, Y(phi0) = {pred['Y']:.6g} Pa, predicted failure stress "
               f"min(Y, 3|T|) = {pred['sigma_f']:.6g} Pa; stresses in Pa, tension positive"])
    plot_tension(out / "tension.png", [("SPH grip stress", res.array("strain"), res.array("stress")),
                                       ("SPH mid-layer <-p + S_zz>", res.array("strain"), res.array("stress_mid"))],
                 pred["T_abs"], pred["sigma_f"], title=f"tension bar, {res.n_particles} particles, "
                                                        f"edot {res.strain_rate:g}/s")
    return {"kind": "tension", "strain_rate": res.strain_rate, "n_particles": res.n_particles, "steps": res.steps,
            "phi0": res.phi0, **pred, "peak_stress": res.peak_stress,
            "peak_over_sigma_f": res.peak_stress / pred["sigma_f"], "peak_over_T_abs": res.peak_stress / pred["T_abs"],
            "strain_at_peak": res.strain_at_peak, "separated": res.separated,
            "strain_at_separation": res.strain_at_separation, "final_stress": float(res.array("stress")[-1]),
            "safeguards": res.safeguards}


def main(argv: list[str] | None = None) -> int:
    args = parser().parse_args(argv)
    from ..errors import ConfigError
    from ..scene.reader import load, to_toml
    try:
        from ..jobs import scene_file  # a file, or the name of a shipped scene, as for `mpisph run`
        scene = load(scene_file(args.job), args.overrides)
        out = Path(args.out)
        out.mkdir(parents=True, exist_ok=True)
        (out / "scene.toml").write_text(to_toml(scene))
        summary = _tension(args, scene, out) if args.kind == "tension" else _compression(args, scene, out)
    except (ConfigError, ValueError) as e:
        print(f"mpisph.calibration: error: {e}", file=sys.stderr)
        return 2
    (out / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
    for k, v in summary.items():
        print(f"{k} = {v}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
