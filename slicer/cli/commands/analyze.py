"""``tpslice analyze ANALYSIS``: the electrical analyses behind a design, as tables."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from tpslice.cli.options import (
    Parser,
    add_board_option,
    add_json_option,
    check_positive,
    float_list,
    load_board,
    ohm_list,
    ohm_value,
    seed,
)
from tpslice.cli.output import emit_table, usage
from tpslice.errors import InputError
from tpslice.files import check_outputs
from tpslice.profiles.defaults import DEFAULT_PRINTER, DEFAULT_TRACE_MATERIAL
from tpslice.profiles.schema import SCHEMAS
from tpslice.progress import Progress


def _output_options(parser: argparse.ArgumentParser) -> None:
    group = parser.add_mutually_exclusive_group()
    add_json_option(group, "print JSON")
    group.add_argument("--csv", action="store_true", help="print CSV")
    parser.add_argument("--plot", type=Path, metavar="PNG", help="also draw a figure")
    add_board_option(parser, "board profile with the design parameters")


def add_parser(commands: Any, common: argparse.ArgumentParser) -> None:
    """The ``analyze`` subparser and its analyses."""
    analyze = commands.add_parser(
        "analyze", parents=[common], help="the electrical analyses behind a design",
        description="Tables on stdout (--json, --csv), optionally a figure (--plot PNG).")
    kinds = analyze.add_subparsers(title="analyses", dest="action", metavar="ANALYSIS",
                                   parser_class=Parser)
    analyze.set_defaults(handler=lambda args, progress: usage(analyze))

    scalability = kinds.add_parser(
        "scalability", parents=[common], help="minimum resistance against the number of "
        "touchpoints", description="For N = 2 … max, both wirings: the minimum conduit "
        "resistance (and single-wire r1) that keeps every pair of delays at least the minimum "
        "gap apart, and the shortest straight conduit whose serpentine holds it.")
    scalability.add_argument("--max-n", type=int, default=30, help="largest N (default 30)")
    scalability.add_argument("--min-gap-us", type=float, help="minimum gap (default: board)")
    scalability.add_argument("--conduit-diameter", type=float, default=5.0,
                             help="conduit diameter, mm (default 5)")
    scalability.add_argument("--safety", type=float, help="keep v_p(0) ≤ SAFETY·v_th instead "
                             "of the hard constraint v_p(0) < v_th (the design uses 0.9)")
    scalability.add_argument("--printer", default=DEFAULT_PRINTER, help="printer profile")
    scalability.add_argument("--trace-material", default=DEFAULT_TRACE_MATERIAL,
                             help="conductive material profile")
    _output_options(scalability)
    scalability.set_defaults(handler=_analyze_scalability)

    robustness = kinds.add_parser(
        "robustness", parents=[common], help="tolerated capacitance shift and accuracy",
        description="Tolerated finger-capacitance shift per touchpoint and Monte Carlo "
        "recognition accuracy. Touchpoint p sits behind R1 + … + Rp.")
    robustness.add_argument("--resistances", type=ohm_list, required=True,
                            help="R1,R2,…,RN in ohms (k and M allowed: 2.2M,300k,…)")
    robustness.add_argument("--wiring", choices=("single", "double"), required=True)
    robustness.add_argument("--c-pf", type=float, help="finger capacitance, pF "
                            "(default: board)")
    robustness.add_argument("--sigma-pf", type=float_list, default=(0, 1, 2, 3, 4, 5),
                            help="spreads of the shift to simulate, pF (default 0,1,2,3,4,5)")
    robustness.add_argument("--trials", type=int, default=100,
                            help="touches per touchpoint per sigma (default 100)")
    robustness.add_argument("--seed", type=seed, default=0, help="simulation seed")
    _output_options(robustness)
    robustness.set_defaults(handler=_analyze_robustness)

    optimise = kinds.add_parser(
        "optimize", parents=[common], help="the single-wire grid search on its own",
        description="The paper's single-wire search: r1 over the board's range, one r for "
        "every conduit up to --max-r; maximise the minimum gap with v_p(0) ≤ safety·v_th.")
    optimise.add_argument("--n", type=int, required=True, help="number of touchpoints")
    optimise.add_argument("--max-r", type=ohm_value, default=2e6,
                          help="most resistance any conduit holds, ohm (default 2M)")
    optimise.add_argument("--wiring", choices=("single",), default="single")
    _output_options(optimise)
    optimise.set_defaults(handler=_analyze_optimise)


def _board_params(args: argparse.Namespace) -> Any:
    from tpslice.electrical.design import DesignParams

    board = load_board(args.board)
    return DesignParams.from_board(board)


def _analyze_scalability(args: argparse.Namespace, progress: Progress) -> int:
    from dataclasses import replace

    from tpslice.deposit.beads import via_ohm_per_mm
    from tpslice.electrical.analyses import ANGLES_DEG, scalability
    from tpslice.electrical.plots import scalability_png
    from tpslice.model.trace_geometry import TraceGeometry
    from tpslice.profiles import load_profile

    check_outputs({"--plot": args.plot})
    if not 2 <= args.max_n <= 200:
        raise InputError(f"--max-n {args.max_n} is out of range; use 2 to 200")
    check_positive("--min-gap-us", args.min_gap_us)
    diameter = SCHEMAS["printer"]["template.conduit_diameter_mm"]
    if not diameter.minimum <= args.conduit_diameter <= diameter.maximum:
        raise InputError(f"--conduit-diameter {args.conduit_diameter:g} mm is out of range; "
                         f"use {diameter.minimum:g} to {diameter.maximum:g} mm")
    if args.safety is not None and not 0 < args.safety <= 1:
        raise InputError(f"--safety {args.safety:g} must be in (0, 1]; the design uses 0.9")
    params = _board_params(args)
    if args.min_gap_us is not None:
        params = replace(params, limits=replace(params.limits,
                                                min_gap_s=args.min_gap_us * 1e-6))
    printer = load_profile(args.printer, "printer")
    material = load_profile(args.trace_material, "material")
    geometry = TraceGeometry.from_profiles(printer, material)
    with progress.step("searching resistances for N = 2…" + str(args.max_n)):
        rows = scalability(args.max_n, params, geometry, material["resistivity.xy_ohm_per_mm"],
                           via_ohm_per_mm(material), args.conduit_diameter, args.safety)
    flat = [{**{k: v for k, v in r.items() if k != "conduit_length_mm"},
             **{f"length_{a}deg_mm": (r["conduit_length_mm"] or {}).get(str(a))
                for a in ANGLES_DEG}} for r in rows]
    columns = ["n", "wiring", "r_ohm", "r1_ohm", "min_gap_us",
               *(f"length_{a}deg_mm" for a in ANGLES_DEG)]
    emit_table(args, rows, flat, columns, lambda: scalability_png(rows))
    return 0


def _analyze_robustness(args: argparse.Namespace, progress: Progress) -> int:
    from dataclasses import replace

    from tpslice.electrical.analyses import robustness
    from tpslice.electrical.plots import robustness_png

    check_outputs({"--plot": args.plot})
    check_positive("--c-pf", args.c_pf)
    if not 1 <= args.trials <= 1_000_000:
        raise InputError(f"--trials {args.trials} is out of range; use 1 to 1000000")
    params = _board_params(args)
    constants = params.constants
    if args.c_pf is not None:
        constants = replace(constants, capacitance_f=args.c_pf * 1e-12)
    result = robustness(args.resistances, args.wiring, constants, args.sigma_pf, args.trials,
                        args.seed)
    rows = result["per_touchpoint"]
    columns = ["p", "delay_us", "eps_low_pf", "eps_high_pf", "eps_low_fraction",
               "eps_high_fraction"]
    emit_table(args, result, rows, columns, lambda: robustness_png(result))
    if not (args.json or args.csv):
        mean = result["mean_eps_range_fraction"]
        print(f"mean ε range over the inner touchpoints: "
              f"{'-' if mean is None else f'{100 * mean:.2f} % of c'}")
        for a in result["accuracy"]:
            print(f"σ = {a['sigma_pf']:g} pF: {100 * a['accuracy']:.1f} % recognised")
    return 0


#: Largest --max-r of ``analyze optimize``, ohm (the grid's memory grows with it).
MAX_GRID_R_OHM = 1e8


def _analyze_optimise(args: argparse.Namespace, progress: Progress) -> int:
    from tpslice.electrical.analyses import optimise_single_wire
    from tpslice.electrical.plots import optimise_png

    check_outputs({"--plot": args.plot})
    if not 1 <= args.n <= 200:
        raise InputError(f"--n {args.n} is out of range; use 1 to 200")
    params = _board_params(args)
    step = params.limits.r_step_ohm
    if not step <= args.max_r <= MAX_GRID_R_OHM:
        raise InputError(f"--max-r {args.max_r:g} ohm is out of range: the grid steps by "
                         f"{step:g} ohm (the board's design.r_step_ohm); use {step:g} to "
                         f"{MAX_GRID_R_OHM:g}")
    result = optimise_single_wire(args.n, args.max_r, params)
    rows = [{"p": p + 1, "delay_us": d, "initial_v": v}
            for p, (d, v) in enumerate(zip(result["delays_us"], result["initial_v"],
                                           strict=True))]
    plot = (lambda: optimise_png(result)) if result["r1_ohm"] is not None else None
    emit_table(args, result, rows, ["p", "delay_us", "initial_v"], plot)
    if not (args.json or args.csv):
        if result["r1_ohm"] is None:
            print(f"no design: no r1 from {params.limits.r1_min_ohm:g} to "
                  f"{params.limits.r1_max_ohm:g} ohm keeps v_p(0) within the safety limit")
            return 1
        print(f"r1 = {result['r1_ohm']:g} ohm, r = {result['r_ohm']:g} ohm, minimum gap "
              f"{result['min_gap_us']:.3f} µs, max v_p(0) {max(result['initial_v']):.3f} V"
              + ("" if result["feasible"] else
                 f" (below the {params.limits.min_gap_s * 1e6:g} µs the design needs)"))
    return 0
