"""`motionpath fit`: the report, the path file it writes (loads, checks, reproduces the fit), the
figure, and clean errors on bad CSVs (file:line:col, exit 2) and bad options."""

from __future__ import annotations

import json
import re

import numpy as np
import pytest

from motionpath.curves.build import build_curves
from motionpath.io.pathfile import load_path
from motionpath.io.takefile import read_take
from tests.helpers import CONFIGS, DEVICES, main_cli

TAKE = CONFIGS / "takes" / "hand-pan-tilt.csv"
HEAD = DEVICES / "sim-pan-tilt.yaml"


def test_the_recorded_take_fits_within_its_tolerance_with_few_keys(tmp_path):
    out = tmp_path / "hand.yaml"
    status, text, err = main_cli("fit", TAKE, "-o", out, "--tolerance", "0.5", "--device", HEAD)
    assert status == 0, err
    take = read_take(str(TAKE))
    path = load_path(out)
    dev = np.abs(take.values - build_curves(path).evaluate(take.time_s))
    doc = None
    status, js, err = main_cli("fit", TAKE, "-o", tmp_path / "again.yaml", "--tolerance", "0.5",
                               "--device", HEAD, "--json")  # fmt: skip
    doc = json.loads(js)
    assert doc["ok"] and doc["limits_ok"]
    outliers = sum(c["outliers"] for c in doc["channels"])
    # every sample but the outliers left out is within the tolerance of the path as loaded
    within = np.nan_to_num(dev) <= 0.5
    assert np.count_nonzero(~within) == outliers
    assert doc["keys"] == len(path.keyframe_time_s) and doc["keys_per_s"] < 5
    assert doc["take_rate_hz"] == 100 and doc["samples"] == take.size
    assert doc["dropped"] > 0 and doc["gaps"]
    for c in doc["channels"]:
        assert c["max_error"] <= 0.5 and 0 < c["rms_error"] < c["max_error"]
    # the report says all of it in words
    assert re.search(r"keys: \d+ over 8.0\d s: [\d.]+ keys/s against the take's 100 samples/s",
                     text)  # fmt: skip
    assert re.search(r"pan +0.5 +0\.\d+ +[\d.]+s +0\.\d+", text)
    assert "limits of the fitted move (device" in text and "EXCEEDED" not in text
    assert f"wrote {out}: natural keys" in text
    # the path carries the take's units and the device's limits, and passes check
    assert [c.unit for c in path.channels] == ["deg", "deg"]
    assert path.channels[0].limits.velocity == 200
    assert main_cli("check", out)[0] == 0
    assert main_cli("check", out, "--device", HEAD)[0] == 0


@pytest.mark.slow  # over half a second: the slow run
def test_the_figure_is_written(tmp_path):
    fig = tmp_path / "fit.svg"
    status, text, err = main_cli("fit", TAKE, "-o", tmp_path / "m.yaml", "--tolerance", "0.5",
                                 "--plot", fig)  # fmt: skip
    assert status == 0, err
    svg = fig.read_text()
    for gid in ("samples:pan", "curve:pan", "band:pan", "keys:pan", "deviation:tilt",
                "outliers:tilt"):  # fmt: skip
        assert f'id="{gid}' in svg, gid


def test_to_stdout_the_path_and_the_report_on_stderr(tmp_path):
    status, text, err = main_cli("fit", TAKE, "--tolerance", "pan=0.5,tilt=0.3", "--ends", "free")
    assert status == 0, err
    assert text.startswith("# Fitted by `motionpath fit`") and "tangent:" in text
    assert "keys:" in err and "<stdout>" in err
    f = tmp_path / "free.yaml"
    f.write_text(text)
    assert main_cli("check", f)[0] == 0


@pytest.mark.slow  # over half a second: the slow run
def test_tolerance_with_a_unit_and_per_channel(tmp_path):
    a = main_cli("fit", TAKE, "-o", tmp_path / "a.yaml", "--tolerance", "0.5deg", "--json")
    b = main_cli("fit", TAKE, "-o", tmp_path / "b.yaml", "--tolerance",
                 f"{0.5 * np.pi / 180!r}rad", "--json")  # fmt: skip
    ta = [c["tolerance"] for c in json.loads(a[1])["channels"]]
    tb = [c["tolerance"] for c in json.loads(b[1])["channels"]]
    assert ta == pytest.approx([0.5, 0.5]) and tb == pytest.approx([0.5, 0.5])
    c = main_cli("fit", TAKE, "-o", tmp_path / "c.yaml", "--tolerance", "1,tilt=0.25", "--json")
    assert [ch["tolerance"] for ch in json.loads(c[1])["channels"]] == [1, 0.25]


def test_a_take_without_units_takes_the_devices(tmp_path):
    f = tmp_path / "plain.csv"
    text = TAKE.read_text().replace("pan[deg],tilt[deg]", "pan,tilt")
    f.write_text(text)
    out = tmp_path / "plain.yaml"
    assert main_cli("fit", f, "-o", out, "--tolerance", "0.5", "--device", HEAD)[0] == 0
    assert [c.unit for c in load_path(out).channels] == ["deg", "deg"]
    assert main_cli("fit", f, "-o", out, "--tolerance", "0.5")[0] == 0
    assert [c.unit for c in load_path(out).channels] == ["", ""]


def test_a_move_beyond_the_devices_limits_is_written_and_exits_1(tmp_path):
    slow = tmp_path / "slow-head.yaml"
    slow.write_text(HEAD.read_text().replace("velocity: 200", "velocity: 30"))
    out = tmp_path / "fast.yaml"
    status, text, err = main_cli("fit", TAKE, "-o", out, "--tolerance", "0.5", "--device", slow)
    assert status == 1
    assert "pan   velocity     limit 30 deg/s" in text and "EXCEEDED" in text
    assert out.exists() and main_cli("check", out)[0] == 1


def _bad(tmp_path, text: str, name: str = "bad.csv"):
    f = tmp_path / name
    f.write_bytes(text.encode() if isinstance(text, str) else text)
    return f, main_cli("fit", f, "-o", tmp_path / "never.yaml", "--tolerance", "0.5")


GOOD = "t,pan[deg],tilt[deg]\n" + "".join(f"{i / 100},{i},{-i}\n" for i in range(20))


@pytest.mark.parametrize(
    ("text", "where", "message"),
    [
        ("x,pan\n0,1\n0.1,2\n", ":1:1:", "the first column must be `t`"),
        ("frame,pan\n0,1\n1,2\n", ":1:1:", "`frame` tables are for `motionpath import`"),
        ("t\n0\n0.1\n", ":1:1:", "names no channel after `t`"),
        (GOOD.replace("0.05,5,-5", "0.05,five,-5"), ":7:6:", "'five' is not a finite number"),
        (GOOD.replace("0.05,5,-5", "0.05,5"), ":7:", "row has 2 fields, but the header has 3"),
        (GOOD.replace("0.05,5,-5", "0.05,5,-5,7"), ":7:", "row has 4 fields"),
        (GOOD.replace("0.05,5,-5", "0.03,5,-5"), ":7:1:", "time 0.03 is not after"),
        (GOOD.replace("0.05,5,-5", "0.04,5,-5"), ":7:1:", "time 0.04 is not after"),
        (GOOD.replace("0.05,5,-5", ",5,-5"), ":7:1:", "the time of this row is missing"),
        (GOOD.replace("0.05,5,-5", "inf,5,-5"), ":7:1:", "'inf' is not a finite number"),
        (GOOD.replace("tilt[deg]", "pan[deg]"), ":1:12:", "column 'pan[deg]' appears twice"),
        (GOOD.replace("tilt[deg]", "tilt[degre]"), ":1:12:", "unknown unit 'degre'; did you mean"),
        (GOOD.replace("tilt[deg]", "2tilt"), ":1:12:", "cannot name a channel"),
        ("# only a comment\n", "bad.csv: no rows of numbers", ""),
        ("t,pan\n", "bad.csv: no rows of numbers", ""),
        ("t,pan\n0,1\n0.1,2\n0.2,3\n", "bad.csv: channel 'pan' has 3 samples", "at least 4"),
        ("t,pan\n0,1\n0.1,\n0.2,\n0.3,2\n0.4,3\n", "channel 'pan' has 3 samples", ""),
        (b"t,pan\n0,\xff\n", "bad.csv: not UTF-8 text", ""),
    ],
)
def test_a_bad_csv_is_refused_at_its_place(tmp_path, text, where, message):
    f, (status, out, err) = _bad(tmp_path, text)
    assert status == 2, err
    first = err.splitlines()[0]
    assert first.startswith(str(f) + where if where.startswith(":") else ""), first
    assert where in first and message in first, first
    assert "Traceback" not in err and not (tmp_path / "never.yaml").exists()


def test_missing_files_and_bad_options_are_clean_errors(tmp_path):
    cases = [
        (["fit", tmp_path / "nope.csv", "--tolerance", "1"], "cannot read"),
        (["fit", TAKE, "--tolerance", "0"], "must be positive"),
        (["fit", TAKE, "--tolerance", "fine"], "--tolerance for pan"),
        (["fit", TAKE, "--tolerance", "pan=1"], "no value for tilt"),
        (["fit", TAKE, "--tolerance", "roll=1"], "'roll' is not a channel of the take"),
        (["fit", TAKE, "--tolerance", "1,2"], "one bare number at most"),
        (["fit", TAKE, "--tolerance", "0.5mm"], "measure different things"),
        (["fit", TAKE, "--tolerance", "1", "--json"], "give -o FILE"),
        (["fit", TAKE, "--tolerance", "1", "--outliers", "-1"], "--outliers"),
        (["fit", TAKE, "-o", tmp_path / "x.yaml", "--tolerance", "1", "--plot", "f.xlsx"],
         "figure format"),
        (["fit", TAKE, "-o", tmp_path / "x.yaml", "--tolerance", "1", "--device",
          DEVICES / "sim-ur5e.yaml"], "not in the take"),
    ]  # fmt: skip
    for args, message in cases:
        status, _, err = main_cli(*args)
        assert status == 2, (args, err)
        assert message in err, (args, err)


def test_a_tolerance_the_take_cannot_meet_says_so(tmp_path):
    status, _, err = main_cli("fit", TAKE, "-o", tmp_path / "x.yaml", "--tolerance", "0.01")
    assert status == 2
    assert re.search(r"(pan|tilt): no spline .* within 0.01 deg of the take: at t=[\d.]+ s "
                     r"\(line \d+\) .*noise .*try a tolerance of", err), err  # fmt: skip
    assert not (tmp_path / "x.yaml").exists()


def test_the_input_is_never_overwritten(tmp_path):
    f = tmp_path / "take.csv"
    f.write_text(TAKE.read_text())
    status, _, err = main_cli("fit", f, "-o", f, "--tolerance", "0.5")
    assert status == 2 and "is an input of this command" in err
    assert f.read_text() == TAKE.read_text()


def test_the_docs_show_what_fit_prints_and_writes(tmp_path):
    """docs/fitting.md's report excerpt and its fitted file are what the command gives."""
    from tests.helpers import REPO

    doc = (REPO / "docs" / "fitting.md").read_text()
    excerpt = re.search(r"The first prints .*?```text\n(.*?)```", doc, re.S).group(1)
    _, text, _ = main_cli("fit", TAKE, "-o", tmp_path / "hand.yaml", "--tolerance", "0.5",
                          "--device", HEAD)  # fmt: skip
    for line in filter(None, excerpt.splitlines()):
        assert line in text.splitlines(), line
    shown = re.search(r"```yaml\n(name: hand-pan-tilt.*?)```", doc, re.S).group(1)
    status, written, _ = main_cli("fit", TAKE, "--tolerance", "1.5")
    assert status == 0
    assert written.endswith(shown)


def test_the_commands_default_outlier_sigma_is_the_librarys():
    from motionpath.fitting.fit import DEFAULT_OUTLIER_SIGMA
    from motionpath_cli.commands import fit

    assert fit.DEFAULT_OUTLIER_SIGMA == DEFAULT_OUTLIER_SIGMA


def test_help_lists_record_and_fit():
    _, text, _ = main_cli("--help")
    assert re.search(r"^\s+record\s+record a move taught by hand", text, re.M)
    assert re.search(r"^\s+fit\s+fit a recorded take", text, re.M)
