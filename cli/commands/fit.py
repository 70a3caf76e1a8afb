"""`motionpath fit TAKE.csv -o move.yaml --tolerance 0.5`: a recording as a path of few keys."""

from __future__ import annotations

import argparse
import sys

from motionpath_cli.commands._common import HelpFormatter, completes, plural

DEFAULT_OUTLIER_SIGMA = 5.0  # as motionpath.fitting.fit.DEFAULT_OUTLIER_SIGMA (not imported here)


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "fit",
        help="fit a recorded take (or any CSV of t,<channels>) as a path of few keys",
        description="Turn a take (what `motionpath record` writes, or any CSV table of "
        "t,<channels>, units in brackets: pan[deg]) into a path file with as few keys as keep "
        "the curve within --tolerance of every sample of every channel: a least-squares cubic "
        "spline whose knots are inserted where the deviation is worst and removed where not "
        "needed, written as keys a person can edit (natural keys at rest, Hermite keys with "
        "tangents with free ends: the file is the fitted curve exactly, and is verified as "
        "loaded). Dropped samples (gaps, empty fields) are bridged; "
        "outliers (single wrong reads) are left out and reported. The report gives the keys "
        "used against the take's rate, the max and RMS error per channel and the limits "
        "check of the fitted move (with --device: the device's limits, as `stream` checks "
        "them). Exit 0, 1 when the fitted move exceeds a limit (the file is written), 2 on "
        "invalid input (a bad CSV: file:line:col) or a tolerance the take cannot meet. The "
        "method is in docs/fitting.md.",
        formatter_class=HelpFormatter,
        epilog="examples:\n"
        "  motionpath fit configs/takes/hand-pan-tilt.csv -o hand.yaml --tolerance 0.5\n"
        "  motionpath fit configs/takes/hand-pan-tilt.csv -o hand.yaml --tolerance pan=0.5,"
        "tilt=0.25 --device configs/devices/sim-pan-tilt.yaml --plot fit.png\n"
        "  motionpath fit configs/takes/hand-pan-tilt.csv -o hand.yaml --tolerance 0.01rad "
        "--ends free --json",
    )
    completes(p.add_argument("file", metavar="TAKE.csv", help="the take: t,<channel>[unit],..."))
    completes(
        p.add_argument(
            "-o", "--output", metavar="OUT", default="-", help="path file (default: stdout)"
        )
    )
    p.add_argument(
        "--tolerance",
        required=True,
        metavar="TOL",
        help="the largest deviation allowed from any sample: one number in each channel's "
        "unit (0.5), with a unit (0.5deg, 2mm: converted to each channel's), or per channel "
        "(pan=0.5,tilt=0.25; a bare number first sets the others)",
    )
    completes(
        p.add_argument(
            "--device",
            metavar="DEVICE.yaml",
            help="the device the move is for: its axes' units where the take has none, its "
            "limits written into the path and checked as `stream` checks them",
        )
    )
    p.add_argument(
        "--ends",
        choices=("rest", "free"),
        default="rest",
        help="rest (default): the move starts and ends at rest (zero velocity and "
        "acceleration), as a rig must, written as natural keys; free: the ends are fitted "
        "too, written as Hermite keys with tangents",
    )
    p.add_argument(
        "--outliers",
        default=str(DEFAULT_OUTLIER_SIGMA),
        metavar="SIGMA",
        help="leave out samples this many robust standard deviations off their neighbours "
        f"and off the fit by more than the tolerance (default {DEFAULT_OUTLIER_SIGMA:g}); "
        "off: fit every sample",
    )
    completes(
        p.add_argument(
            "--plot",
            metavar="FIG",
            help="draw the take, the fitted curve, the keys and the error band (.png/.svg/.pdf)",
        )
    )
    p.add_argument("--name", help="the path's `name:` (default: the take's file name)")
    p.add_argument(
        "--json", action="store_true", help="the report as JSON on stdout (needs -o FILE)"
    )
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    from motionpath.errors import InputError
    from motionpath.fitting.fit import fit_take
    from motionpath.io.takefile import read_take
    from motionpath_cli.output import atomic_output
    from motionpath_cli.progress import Busy

    to_stdout = args.output in (None, "-")
    if args.json and to_stdout:
        raise InputError("--json prints the report on stdout: give -o FILE for the path")
    sigma = _outlier_sigma(args.outliers)
    plot_format = None
    if args.plot:
        from motionpath_cli.commands.plot import figure_format

        plot_format = figure_format(args.plot, None)
    with Busy(f"reading {args.file}") as busy:
        take = read_take(args.file)
        device, specs, comments = None, {}, []
        if args.device:
            device, take, specs = _device_units(args.device, take)
            comments.append(f"Limits: the device's, from {args.device} ({device.name}).")
        tolerance = parse_tolerance(args.tolerance, take.channels, take.units)
        busy.stage(f"fitting {args.file}")
        fit = fit_take(take, tolerance, ends=args.ends, outlier_sigma=sigma, name=args.name,
                       channel_specs=specs, comments=comments)  # fmt: skip
        busy.stage("checking the fitted move")
        report = _limits_check(fit, device)
        if args.plot:
            busy.stage(f"drawing {args.plot}")
            from motionpath.plotting.fit import fit_figure
            from motionpath.plotting.style import save_figure

            figure = fit_figure(fit)
    with atomic_output(args.output, inputs=[args.file]) as out:
        out.write(fit.text)
    if args.plot:
        with atomic_output(args.plot, binary=True, inputs=[args.file]) as stream:
            save_figure(figure, stream, plot_format)
    target = "<stdout>" if to_stdout else args.output
    if args.json:
        import json

        print(json.dumps(report_dict(args, fit, report, target), indent=2))
    else:
        text = report_text(args, fit, report, target)
        print(text, file=sys.stderr if to_stdout else sys.stdout)
    return 0 if report.ok else 1


def _outlier_sigma(text: str) -> float | None:
    from motionpath.errors import InputError

    if text.strip().lower() in ("off", "none", "0"):
        return None
    try:
        value = float(text)
    except ValueError:
        raise InputError(f"--outliers {text!r}: a number of sigmas (e.g. 5) or off") from None
    if not value > 0 or value == float("inf"):
        raise InputError(f"--outliers {text!r}: a positive number of sigmas, or off")
    return value


def parse_tolerance(text: str, channels: tuple[str, ...], units: tuple[str, ...]) -> dict:
    """--tolerance as a value per channel in its unit (see the option's help)."""
    from motionpath.errors import InputError
    from motionpath.units import parse_quantity

    default, given = None, {}
    for part in (p.strip() for p in text.split(",")):
        if not part:
            continue
        name, eq, value = part.partition("=")
        if not eq:
            if default is not None:
                raise InputError(f"--tolerance {text!r}: one bare number at most (then NAME=TOL)")
            default = value = name
            name = None
        else:
            name = name.strip()
            if name not in channels:
                raise InputError(
                    f"--tolerance: {name!r} is not a channel of the take ({', '.join(channels)})"
                )
        for ch, unit in zip(channels, units, strict=True):
            if name is not None and ch != name:
                continue
            if name is None and ch in given:
                continue
            try:
                tol = parse_quantity(value, unit)
            except InputError as exc:
                raise InputError(f"--tolerance for {ch} (in {unit or 'no unit'}): {exc}") from None
            if not tol > 0 or tol == float("inf"):
                raise InputError(f"--tolerance for {ch}: must be positive, got {value.strip()!r}")
            given[ch] = tol
    missing = [ch for ch in channels if ch not in given]
    if missing:
        raise InputError(
            f"--tolerance names no value for {', '.join(missing)}: give one number for all, "
            "or NAME=TOL for each"
        )
    return given


def _device_units(device_file: str, take):
    """The device's config; the take with the device's units where it has none; per channel
    the device's limits where the units agree (written into the path)."""
    import dataclasses

    from motionpath.devices.session import prepare_device
    from motionpath.errors import InputError
    from motionpath.io.devicefile import load_device_file
    from motionpath.units import same_unit

    _, config = prepare_device(load_device_file(device_file))
    axes = {a.channel: a for a in config.axes}
    units, specs = list(take.units), {}
    for c, ch in enumerate(take.channels):
        axis = axes.get(ch)
        if axis is None:
            continue
        if not units[c]:
            units[c] = axis.unit
        if not same_unit(units[c], axis.unit):
            continue  # another unit of the kind: the check converts (a different kind: refused)
        limits = {k: (list(v) if k == "position" else v)
                  for k, v in axis.limits.by_kind().items() if v is not None}  # fmt: skip
        if limits:
            specs[ch] = {"limits": limits}
    missing = [ch for ch in config.channels if ch not in take.channels]
    if missing:
        raise InputError(
            f"{device_file}: the device's axes {', '.join(missing)} are not in the take "
            f"({', '.join(take.channels)})"
        )
    return config, dataclasses.replace(take, units=tuple(units)), specs


def _limits_check(fit, device):
    """The pre-flight of the fitted move: with a device exactly as `stream` would check it."""
    from motionpath.checks.preflight import preflight

    return preflight(fit.path, device)


def report_text(args, fit, report, target: str) -> str:
    take = fit.take
    rate = take.sample_rate_hz
    lo, hi = fit.path.interval
    dropped = fit.dropped
    missing = sum(c.missing for c in fit.channels)
    outliers = sum(c.outliers for c in fit.channels)
    extra = []
    if dropped:
        extra.append(f"{plural(dropped, 'dropped sample')} in {plural(len(fit.gaps), 'gap')}")
    if missing:
        extra.append(f"{plural(missing, 'missing value')}")
    extra.append(f"{plural(outliers, 'outlier')} left out")
    out = [
        f"{args.file}: {plural(take.size, 'sample')} of {', '.join(take.channels)}, "
        f"{take.time_s[0]:g} to {take.time_s[-1]:g} s at {rate:.4g} Hz ({'; '.join(extra)})",
        f"fit: {fit.method}; ends {'at rest' if fit.ends == 'rest' else 'free'}",
        f"keys: {fit.keys} over {hi - lo:.4g} s: {fit.keys_per_s:.3g} keys/s against the "
        f"take's {rate:.4g} samples/s ({take.size / fit.keys:.3g} samples per key)",
        "",
    ]
    width = max(len(c.channel) for c in fit.channels)
    out.append(f"  {'channel':<{width}}  {'tolerance':>10}  {'max error':>10}  {'at t':>9}  "
               f"{'rms error':>10}  {'noise':>8}  {'outliers':>8}  {'peak vel':>10}  "
               f"{'peak acc':>10}")  # fmt: skip
    for c in fit.channels:
        u = f" {c.unit}" if c.unit else ""
        out.append(
            f"  {c.channel:<{width}}  {c.tolerance:>10.4g}  {c.max_error:>10.4g}  "
            f"{c.max_error_time_s:>8.4g}s  {c.rms_error:>10.4g}  {c.noise_sigma:>8.3g}  "
            f"{c.outliers:>8}  {c.peak_velocity:>10.4g}  {c.peak_acceleration:>10.4g}  "
            f"{'ok' if c.ok else 'ABOVE'}{u}"
        )
    for c in fit.channels:
        if c.follows_noise:
            out.append(
                f"  note: {c.channel}'s tolerance {c.tolerance:g} is under {3:g} sigma of the "
                f"take's noise ({c.noise_sigma:.3g}): the keys follow the noise; a tolerance "
                f"of {4 * c.noise_sigma:.2g} or more gives a smooth move with fewer keys"
            )
        if c.outliers:
            out.append(
                f"  note: {plural(c.outliers, 'outlier')} of {c.channel} left out, up to "
                f"{c.outlier_max_off:.4g}{' ' + c.unit if c.unit else ''} off the fit"
            )
    out.append("")
    where = f"device {args.device} ({report.device.name})" if report.device is not None else (
        "the path's own limits" if any(ch.limits and not ch.limits.empty
                                       for ch in fit.path.channels) else "no limits given"
    )  # fmt: skip
    out.append(f"limits of the fitted move ({where}; checked at {report.rate_hz:g} Hz)")
    if not report.limits:
        out.append("  none to check: give --device (or add limits to the path) to check them")
    for r in report.limits:
        verdict = "ok" if r.ok else "EXCEEDED"
        if r.kind == "position":
            value = f"{r.value:+.6g}"
        else:
            value = f"{r.value:+.6g} ({100 * abs(r.value) / r.limit:.0f}%)"
        out.append(f"  {r.channel:<{width}}  {r.kind:<12} limit {r.limit_text():<22} worst "
                   f"{value} at t={r.time_s:.4f} s  {verdict}")  # fmt: skip
    for r in report.failures:
        out.append(f"  {r.describe()}")
    out.append("")
    out.append(
        f"wrote {target}: {fit.form}, the fitted curve exactly"
        + (f"; figure {args.plot}" if args.plot else "")
    )
    return "\n".join(out)


def report_dict(args, fit, report, target: str) -> dict:
    take = fit.take
    return {
        "ok": fit.ok and report.ok,
        "file": args.file,
        "output": target,
        "method": fit.method,
        "ends": fit.ends,
        "samples": take.size,
        "take_rate_hz": take.sample_rate_hz,
        "interval_s": list(fit.path.interval),
        "keys": fit.keys,
        "keys_per_s": fit.keys_per_s,
        "key_time_s": fit.key_time_s.tolist(),
        "dropped": fit.dropped,
        "gaps": [dict(start_s=g.start_s, end_s=g.end_s, dropped=g.dropped) for g in fit.gaps],
        "channels": [c.as_dict() for c in fit.channels],
        "limits_ok": report.ok,
        "limits": [r.as_dict() for r in report.limits],
        "device": None if report.device is None else {"file": args.device,
                                                      "name": report.device.name},
    }  # fmt: skip
