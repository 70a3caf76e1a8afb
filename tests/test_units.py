"""Units are quantities: unknown ones are refused where written, spellings of one unit agree,
units of one kind convert between path and device, and --step takes a unit."""

from __future__ import annotations

import numpy as np
import pytest

from motionpath.checks.preflight import preflight
from motionpath.devices.drivers.loopback import LoopbackDevice
from motionpath.devices.pacing import ManualClock
from motionpath.devices.session import prepare_device, stream_path
from motionpath.errors import InputError, PathFileError
from motionpath.io.devicefile import parse_device_file
from motionpath.io.pathfile import parse_path
from motionpath.units import canonical, parse_quantity, same_unit, unit_factor
from tests.helpers import CONFIGS, main_cli

PATH = """\
channels:
  slide: {unit: mm, limits: {velocity: 200, acceleration: 400}}
  pan: {unit: degrees}
keyframes:
  - {t: 0, slide: 0, pan: 0}
  - {t: 2, slide: 150, pan: 20}
"""

DEVICE = """\
driver: loopback
rate: 100
axes:
  slide: {axis: 0, unit: m, scale: 1, limits: {position: [0, 1.2], velocity: 0.1}}
  pan: {axis: 1, unit: deg, ticks_per_rev: 3600}
"""


def test_spellings_of_one_unit_are_one_unit_and_kinds_convert():
    assert canonical("degrees") == canonical("degree") == canonical("deg") == "deg"
    assert canonical("millimetre") == canonical("millimeter") == "mm"
    assert same_unit("rad", "radian") and not same_unit("mm", "m")
    assert unit_factor("m", "mm") == pytest.approx(1000.0, rel=1e-15)
    assert unit_factor("rev", "deg") == pytest.approx(360.0, rel=1e-15)
    assert unit_factor("deg", "rad") == pytest.approx(np.pi / 180, rel=1e-15)
    with pytest.raises(InputError, match="'mm' and 'deg' measure different things"):
        unit_factor("mm", "deg")
    assert parse_quantity("5", "mm") == 5.0
    assert parse_quantity("5mm", "m") == pytest.approx(0.005, rel=1e-15)
    assert parse_quantity("0.5 m", "mm") == pytest.approx(500.0, rel=1e-15)
    with pytest.raises(InputError, match="measure different things"):
        parse_quantity("90deg", "mm")
    with pytest.raises(InputError, match="not a number with a unit"):
        parse_quantity("five", "mm")


@pytest.mark.parametrize(
    ("old", "new", "at", "message"),
    [
        ("unit: mm,", "unit: milimetres,", "2:17", "unknown unit 'milimetres'"),
        (
            "unit: degrees}",
            "unit: degres}",
            "3:15",
            "unknown unit 'degres'; did you mean 'degree'?",
        ),
        ("unit: degrees}", "unit: 2 deg}", "3:15", "unknown unit '2 deg'"),
    ],
)
def test_an_unknown_unit_is_refused_where_it_is_written(tmp_path, old, new, at, message):
    f = tmp_path / "p.yaml"
    f.write_text(PATH.replace(old, new))
    status, _, err = main_cli("validate", f)
    assert status == 2 and err.startswith(f"{f}:{at}: ") and message in err, err
    assert "Traceback" not in err


def test_an_unknown_unit_in_a_device_file_is_refused_where_written():
    with pytest.raises(PathFileError, match=r"d.yaml:4:26: .*unknown unit 'metrz'"):
        parse_device_file(DEVICE.replace("unit: m,", "unit: metrz,"), "d.yaml")


def test_a_device_axis_in_another_unit_of_the_same_kind_is_converted():
    path = parse_path(PATH, "p.yaml")
    config = parse_device_file(DEVICE, "d.yaml")
    report = preflight(path, config)
    slide = next(a for a in report.device.axes if a.channel == "slide")
    assert slide.unit == "mm" and slide.scale == pytest.approx(1e-3, rel=1e-15)
    assert slide.limits.position == pytest.approx((0.0, 1200.0), rel=1e-15)
    assert slide.limits.velocity == pytest.approx(100.0, rel=1e-15)  # 0.1 m/s
    pan = next(a for a in report.device.axes if a.channel == "pan")
    assert pan.unit == "degrees" and pan.scale == pytest.approx(10.0)  # deg is degrees
    lim = next(x for x in report.axis_limits if x.channel == "slide")
    assert lim.velocity == pytest.approx(100.0) and lim.velocity_source == "device"
    # 150 mm in 2 s peaks over 100 mm/s: refused in the words check uses, in mm
    assert not report.ok
    assert (
        "slide velocity" in report.failures[0].describe()
        and "mm/s" in report.failures[0].describe()
    )


def test_the_device_receives_its_own_unit():
    path = parse_path(PATH.replace("slide: 150", "slide: 100"), "p.yaml")
    config = parse_device_file(DEVICE.replace("velocity: 0.1", "velocity: 0.2"), "d.yaml")
    done = stream_path(path, config, clock=ManualClock(), dry_run=True)
    assert done.outcome == "completed"
    driver, _ = prepare_device(preflight(path, config).device)  # as stream_path builds it
    assert isinstance(driver, LoopbackDevice)
    driver.open()
    driver.send(np.array([100.0, 20.0]))  # 100 mm, 20 deg in the path's units
    np.testing.assert_allclose(driver._raw, [0.1, 200.0], rtol=1e-15)  # metres, tenths of deg
    driver.close()


def test_units_of_different_kinds_are_refused_at_the_axis(tmp_path):
    path = parse_path(PATH, "p.yaml")
    config = parse_device_file(DEVICE.replace("unit: m, scale: 1", "unit: deg, scale: 1"), "d.yaml")
    with pytest.raises(
        PathFileError,
        match=r"d.yaml:4:3: .*'slide' is in 'mm' in the path but "
        r"the device file maps it as 'deg': they measure different things",
    ):
        preflight(path, config)


def test_step_takes_a_unit(tmp_path):
    crane = CONFIGS / "crane-hermite.yaml"  # metres
    a, b = tmp_path / "a.csv", tmp_path / "b.csv"
    assert main_cli("sample", crane, "--by", "arclength", "--step", "5mm", "-o", a)[0] == 0
    assert main_cli("sample", crane, "--by", "arclength", "--step", "0.005", "-o", b)[0] == 0
    assert a.read_bytes() == b.read_bytes()
    status, _, err = main_cli("sample", crane, "--by", "arclength", "--step", "5deg", "-o", a)
    assert status == 2 and "--step: 'degree' and 'm' measure different things" in err
