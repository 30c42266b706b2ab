"""
The IIO reader, calibration and sensor checks without ROS, on fake IIO trees.

A fake tree (pneumatic_pwm_ctrl.hardware.fake_iio) holds the sysfs files the
kernel exposes in a temporary folder; a FIFO stands in for the buffered character
device /dev/iio:deviceN (the fake packs scans by its own code, so the reader's
layout is checked against an independent packer and against hand-computed bytes).
What is checked: scan-type parsing and decoding (properties), the kernel's scan
layout, device lookup, value_mV = (raw + offset) * scale, unreadable channels,
buffered capture control and draining, the two-point calibration and its CLI, and
the stuck rule: a frozen code is stuck exactly at the window, a sealed chamber at
rest (the plant with every valve closed, through the ADC) never is.
"""

import math
import os
import random

from hypothesis import given, settings, strategies as st
from pneumatic_pwm_ctrl.core.params import (ParameterError, PlantParams, RigParams, SENSOR_NAMES,
                                            SensorParams)
from pneumatic_pwm_ctrl.core.plant.cylinder import PneumaticPlant
from pneumatic_pwm_ctrl.hardware import calibration
from pneumatic_pwm_ctrl.hardware.calibration import CalibrationError, two_point
from pneumatic_pwm_ctrl.hardware.fake_iio import ADC12, ADC16, FakeIIODevice
from pneumatic_pwm_ctrl.hardware.iio import (find_device, IIOError, IIOReader, parse_scan_type,
                                             scan_layout)
from pneumatic_pwm_ctrl.hardware.plausibility import (min_stuck_window, same_code_probability,
                                                      STUCK_FALSE_ALARM, StuckDetector)
from pneumatic_pwm_ctrl.hardware.sensors import open_reader, SensorFrontEnd
import pytest


@pytest.fixture
def tree(tmp_path):
    """Return (sysfs root, dev root) folders of a fake IIO tree."""
    sys_root, dev_root = tmp_path / 'sys', tmp_path / 'dev'
    sys_root.mkdir()
    dev_root.mkdir()
    return str(sys_root), str(dev_root)


# --- scan types and layout ------------------------------------------------------------
@pytest.mark.parametrize('text, fields', [
    ('le:s12/16>>4', (False, True, 12, 16, 1, 4)),
    ('be:u16/16>>0', (True, False, 16, 16, 1, 0)),
    ('le:s64/64>>0', (False, True, 64, 64, 1, 0)),
    ('be:s24/32X2>>8', (True, True, 24, 32, 2, 8)),
    ('le:u10/16', (False, False, 10, 16, 1, 0)),
])
def test_parse_scan_type(text, fields):
    stype = parse_scan_type(text + '\n')
    assert tuple(stype) == fields
    assert parse_scan_type(str(stype)) == stype


@pytest.mark.parametrize('bad', ['', 'xx:s12/16>>4', 'le:s12/12>>4', 'le:s12/24>>0',
                                 'le:q12/16>>0', 'le:s0/16>>0', 'le:s16/16>>1'])
def test_malformed_scan_type_refused(bad):
    with pytest.raises(IIOError):
        parse_scan_type(bad)


@settings(max_examples=200, deadline=None)
@given(st.sampled_from([8, 16, 32, 64]), st.data(), st.booleans(), st.booleans())
def test_decode_inverts_the_kernel_packing(storage, data, signed, big):
    bits = data.draw(st.integers(1, storage))
    shift = data.draw(st.integers(0, storage - bits))
    lo, hi = ((-(1 << (bits - 1)), (1 << (bits - 1)) - 1) if signed else (0, (1 << bits) - 1))
    code = data.draw(st.integers(lo, hi))
    junk = data.draw(st.integers(0, (1 << shift) - 1))   # other bits below the value
    word = ((code & ((1 << bits) - 1)) << shift) | junk
    raw = word.to_bytes(storage // 8, 'big' if big else 'little')
    stype = parse_scan_type(f"{'be' if big else 'le'}:{'s' if signed else 'u'}"
                            f'{bits}/{storage}>>{shift}')
    assert stype.decode(stype.struct().unpack(raw)[0]) == code
    assert stype.code_range() == (lo, hi)


def test_scan_layout_is_the_kernels():
    types = ('le:u16/16>>0', 'le:s64/64>>0', 'le:u8/8>>0', 'le:u32/32>>0')
    u16, s64, u8, u32 = (parse_scan_type(t) for t in types)
    # two 16-bit channels then the timestamp: padded to 8, 16 bytes in all
    assert scan_layout({5: s64, 0: u16, 2: u16}) == ({0: 0, 2: 2, 5: 8}, 16)
    assert scan_layout({0: u8, 1: u32}) == ({0: 0, 1: 4}, 8)
    assert scan_layout({3: u16, 1: u16, 2: u16}) == ({1: 0, 2: 2, 3: 4}, 6)
    assert scan_layout({}) == ({}, 0)


def test_fake_device_packs_what_the_reader_reads(tree):
    sys_root, dev_root = tree
    fake = FakeIIODevice(sys_root, dev_root=dev_root, **ADC16)
    reader = IIOReader('ads8688', [0, 2], sys_root, dev_root, buffered=True)
    try:
        assert reader.scan_bytes == 4
        assert fake.pack_scan({0: 0x1234, 2: 0xABCD}) == bytes([0x12, 0x34, 0xAB, 0xCD])
    finally:
        reader.close()
        fake.close()


# --- sysfs reads ----------------------------------------------------------------------
def test_find_device_by_name_label_and_folder(tree):
    sys_root, _ = tree
    FakeIIODevice(sys_root, name='ads8688', index=0)
    FakeIIODevice(sys_root, name='mcp3208', index=3, label='rig-adc')
    FakeIIODevice(sys_root, name='mcp3208', index=4)
    assert find_device('ads8688', sys_root).endswith('iio:device0')
    assert find_device('rig-adc', sys_root).endswith('iio:device3')
    assert find_device('iio:device4', sys_root).endswith('iio:device4')
    with pytest.raises(IIOError, match='2 IIO devices named'):
        find_device('mcp3208', sys_root)
    with pytest.raises(IIOError, match=r'no IIO device .ads1115.*have: iio:device0 '):
        find_device('ads1115', sys_root)
    with pytest.raises(IIOError, match='have: none'):
        find_device('ads8688', os.path.join(sys_root, 'nothing'))


@pytest.mark.parametrize('shared', [False, True])
def test_volts_are_raw_plus_offset_times_scale(tree, shared):
    sys_root, _ = tree
    fake = FakeIIODevice(sys_root, shared_scale=shared, **ADC16)
    reader = IIOReader('ads8688', [3, 1], sys_root)
    for code in (0, 1, 32767, 32768, 40000, 65535):
        fake.write_raw(3, code)
        fake.write_raw(1, 65535 - code)
        assert reader.read(0.0)
        assert reader.raw == [code, 65535 - code]
        assert reader.volts[0] == (code - 32768) * 0.3125e-3
        assert reader.volts[1] == (65535 - code - 32768) * 0.3125e-3
    assert reader.lsb_volts == [0.3125e-3, 0.3125e-3]
    reader.close()


def test_missing_scale_or_channel_refused(tree):
    sys_root, _ = tree
    fake = FakeIIODevice(sys_root, channels=2)
    with pytest.raises(IIOError, match='no voltage channel 5'):
        IIOReader('ads8688', [0, 5], sys_root)
    os.remove(os.path.join(fake.path, 'in_voltage1_scale'))
    with pytest.raises(IIOError, match='in_voltage_scale'):
        IIOReader('ads8688', [0, 1], sys_root)
    with pytest.raises(IIOError, match='distinct'):
        IIOReader('ads8688', [0, 0], sys_root)


@pytest.mark.parametrize('text', ['', 'garbage\n', '12.5\n'])
def test_unreadable_channel_is_reported_and_recovers(tree, text):
    sys_root, _ = tree
    fake = FakeIIODevice(sys_root, **ADC16)
    reader = IIOReader('ads8688', [0, 1, 2, 3], sys_root)
    fake.write_raw(0, 100)
    fake.write_text(2, text)
    assert not reader.read(0.0)
    assert reader.errors[2] and 'in_voltage2_raw' in reader.errors[2]
    assert reader.errors[0] == reader.errors[1] == reader.errors[3] == ''
    assert reader.raw[0] == 100                     # the others are still read
    fake.write_raw(2, 4321)
    assert reader.read(1.0) and reader.raw[2] == 4321 and reader.errors == [''] * 4
    reader.close()


# --- buffered capture (FIFO for /dev/iio:deviceN) ---------------------------------------
def test_buffered_capture_control_and_newest_scan(tree):
    sys_root, dev_root = tree
    fake = FakeIIODevice(sys_root, dev_root=dev_root, **ADC12)
    reader = IIOReader('ads8688', [3, 0, 1], sys_root, dev_root, buffered=True,
                       buffer_length=32)
    try:
        assert fake.read_control('buffer/enable') == '1'
        assert fake.read_control('buffer/length') == '32'
        assert [c for _, _, c in fake.enabled()] == [0, 1, 3]      # no timestamp
        assert reader.scan_bytes == 6
        assert not reader.read(0) and reader.stale                 # nothing yet
        fake.push_scan({0: -2048, 1: 5, 3: 2047})
        fake.push_scan({0: -1, 1: 6, 3: 100})                      # two waiting: newest
        assert reader.read(1) and not reader.stale
        assert reader.raw == [100, -1, 6]
        assert reader.volts == [100 * 5e-3, -1 * 5e-3, 6 * 5e-3]
        assert not reader.read(2) and reader.stale and reader.raw == [100, -1, 6]
        fake.push_scan({0: 7, 1: 8, 3: -9})
        assert reader.read(3) and reader.raw == [-9, 7, 8]
    finally:
        reader.close()
        fake.close()
    assert fake.read_control('buffer/enable') == '0'


def test_buffered_partial_scan_waits_for_the_rest(tree):
    sys_root, dev_root = tree
    fake = FakeIIODevice(sys_root, dev_root=dev_root, **ADC16)
    reader = IIOReader('ads8688', [0, 1], sys_root, dev_root, buffered=True)
    try:
        fd = os.open(fake.dev, os.O_WRONLY | os.O_NONBLOCK)
        scan = fake.pack_scan({0: 1000, 1: 2000})
        os.write(fd, scan[:3])
        assert not reader.read(0) and reader.stale
        os.write(fd, scan[3:])
        assert reader.read(1) and reader.raw == [1000, 2000]
        os.close(fd)
    finally:
        reader.close()


def test_buffered_needs_scan_elements(tree):
    sys_root, dev_root = tree
    fake = FakeIIODevice(sys_root, dev_root=dev_root)
    os.rename(os.path.join(fake.path, 'scan_elements'), os.path.join(fake.path, 'x'))
    with pytest.raises(IIOError, match='no buffered capture'):
        IIOReader('ads8688', [0], sys_root, dev_root, buffered=True)


# --- calibration ----------------------------------------------------------------------
finite = st.floats(-1e6, 1e6, allow_nan=False)


@settings(max_examples=200, deadline=None)
@given(finite, st.floats(-1e5, 1e5).filter(lambda g: abs(g) > 1e-3),
       st.floats(-10, 10), st.floats(-10, 10))
def test_two_point_recovers_a_line(offset, gain, v1, v2):
    if abs(v2 - v1) < calibration.MIN_SEPARATION_V:
        with pytest.raises(CalibrationError):
            two_point(v1, offset + gain * v1, v2, offset + gain * v2)
        return
    o, g = two_point(v1, offset + gain * v1, v2, offset + gain * v2)
    scale = abs(offset) + abs(gain) * 10
    assert math.isclose(g, gain, rel_tol=1e-6, abs_tol=1e-6 * scale)
    for v in (v1, v2, 0.0):
        assert math.isclose(o + g * v, offset + gain * v, abs_tol=1e-6 * scale)


@pytest.mark.parametrize('args, match', [
    ((1.0, 1e5, 1.0, 2e5), 'apart'),
    ((1.0, 1e5, 1.005, 2e5), 'apart'),
    ((1.0, 1e5, 3.0, 1e5), 'gain would be 0'),
    ((math.nan, 1e5, 3.0, 2e5), 'finite'),
    ((1.0, math.inf, 3.0, 2e5), 'finite'),
])
def test_two_point_refuses_degenerate_input(args, match):
    with pytest.raises(CalibrationError, match=match):
        two_point(*args)


def test_calibrate_cli_fit_gives_loadable_parameters(capsys, tmp_path):
    from pneumatic_pwm_ctrl.core.experiments.scenarios import read_param_yaml, split_groups
    assert calibration.main(['fit', '--sensor', 'pressure_n', '1.0', '1.1e5',
                             '4.0', '4.1e5']) == 0
    path = tmp_path / 'cal.yaml'
    path.write_text(capsys.readouterr().out)
    _, groups = split_groups(read_param_yaml(str(path)))
    sensors = SensorParams.from_dict(groups['sensors'])
    assert math.isclose(sensors.pressure_n_gain, 1e5)
    assert math.isclose(sensors.pressure_n_offset, 1e4)
    assert calibration.main(['fit', '--sensor', 'load_cell', '2', '5', '2', '9']) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith('pneumatic_calibrate: error:')


def test_calibrate_cli_measure_reads_mean_and_noise(tree, capsys):
    sys_root, _ = tree
    fake = FakeIIODevice(sys_root, **ADC16)
    fake.write_raw(1, 40000)
    assert calibration.main(['measure', '--channel', '1', '--sysfs-root', sys_root,
                             '--samples', '10']) == 0
    out = capsys.readouterr().out
    assert f'mean {(40000 - 32768) * 0.3125e-3:.6f} V' in out and '1 distinct codes' in out
    assert calibration.main(['measure', '--channel', '1', '--sysfs-root', sys_root,
                             '--device', 'nothing']) == 2


def test_sensor_params_consistency():
    SensorParams().validate()
    for bad, match in [({'position_gain': 0.0}, 'position_gain'),
                       ({'load_cell_min': 300.0}, 'load_cell_min'),
                       ({'pressure_p_min': 0.0}, 'pressure_p_min'),
                       ({'pressure_n_channel': 1}, 'channels'),
                       ({'stuck_window': 1}, 'stuck_window')]:
        with pytest.raises(ParameterError, match=match):
            SensorParams.from_dict(bad)


# --- stuck rule -----------------------------------------------------------------------
@pytest.mark.parametrize('sigma', [0.25, 0.5, 1.0, 3.0])
def test_same_code_probability_matches_sampling(sigma):
    rng = random.Random(1)
    n = 40000
    hits = sum(round(rng.gauss(0.0, sigma)) == 0 for _ in range(n))
    p = same_code_probability(sigma)
    assert abs(hits / n - p) < 4 * math.sqrt(p * (1 - p) / n) + 1e-3


@pytest.mark.parametrize('window', [10, 25, 200])
def test_frozen_code_is_stuck_exactly_at_the_window(window):
    det = StuckDetector(window, sigma_codes=50.0)
    assert det.armed
    flags = [det.update(1234) for _ in range(window + 5)]
    assert flags == [False] * (window - 1) + [True] * 6
    assert not det.update(1235)                  # a new code: recovered at once


@settings(max_examples=60, deadline=None)
@given(st.integers(8, 200), st.floats(0.0, 1.0), st.floats(-3e4, 3e4),
       st.integers(0, 2 ** 32 - 1))
def test_live_noise_is_never_stuck_when_the_check_is_armed(window, extra, mean, seed):
    # the quietest noise the window arms (bisection), and up to twice that
    lo, hi = 0.05, 100.0
    for _ in range(60):
        mid = (lo + hi) / 2
        lo, hi = (lo, mid) if StuckDetector(window, mid).armed else (mid, hi)
    sigma = hi * (1 + extra)
    det = StuckDetector(window, sigma)
    assert det.armed
    rng = random.Random(seed)
    assert not any(det.update(round(rng.gauss(mean, sigma))) for _ in range(3000))


def test_quiet_channel_is_not_armed_and_says_which_window_would_be():
    det = StuckDetector(25, 0.4)
    assert not det.armed and 'needs stuck_window >=' in det.describe()
    need = min_stuck_window(0.4)
    assert StuckDetector(need, 0.4).armed and not StuckDetector(need - 1, 0.4).armed
    assert same_code_probability(0.4) ** (need - 1) <= STUCK_FALSE_ALARM
    assert not StuckDetector(1000, 0.0).armed and min_stuck_window(0.0) is None


def _write_measurement(fake, params, values):
    for name, value in zip(SENSOR_NAMES, values):
        ch, offset, gain, *_ = params.sensor(name)
        fake.write_raw(ch, fake.code_for_volts((value - offset) / gain))


@pytest.mark.parametrize('adc', ['16 bit', '12 bit'])
def test_sealed_chamber_at_rest_is_not_stuck_but_a_frozen_adc_is(tree, adc):
    """
    Every valve closed, piston at rest: the readings are noise about constants.

    16 bit: every check is armed at the default window.  12 bit: the sensors' noise
    is 0.4-0.7 codes, so the window is lengthened to the one min_stuck_window gives.
    """
    sys_root, _ = tree
    fake = FakeIIODevice(sys_root, **(ADC16 if adc == '16 bit' else ADC12))
    params = SensorParams(sysfs_root=sys_root)
    if adc == '12 bit':
        sigmas = [params.sensor(n)[5] / abs(params.sensor(n)[2]) / fake.lsb_volts()
                  for n in SENSOR_NAMES]
        assert max(sigmas) < 1.0
        params = SensorParams(sysfs_root=sys_root,
                              stuck_window=max(min_stuck_window(s) for s in sigmas))
    front = SensorFrontEnd(params, RigParams(), 500.0, open_reader(params))
    assert all(chk.stuck.armed for chk in front.checks)
    plant = PneumaticPlant(params=PlantParams(coulomb_friction=2.0, static_friction=3.0), seed=3)
    plant.command(0.0, (0, 0, 0, 0))
    dt_ns = 2_000_000
    for k in range(1500):
        plant.advance((k + 1) * 0.002, 0.0)
        m = plant.measure()
        _write_measurement(fake, params, (m.y, m.p_p, m.p_n, m.force))
        assert front.sample(k * dt_ns), front.faults()
    assert abs(plant.x[1]) < 1e-6                         # it really was at rest
    # The ADC freezes: the last sample's codes repeat; the channel with the longest
    # run of equal codes so far reaches the window first.
    run = max(chk.stuck.run for chk in front.checks)
    w = params.stuck_window
    assert run < w
    published = [front.sample((1500 + k) * dt_ns) for k in range(w + 3)]
    assert published == [True] * (w - run - 1) + [False] * (run + 4)
    assert set(front.faults()) == {f'{s}_stuck' for s in SENSOR_NAMES}
    _write_measurement(fake, params, (m.y + 0.001, m.p_p + 1e4, m.p_n - 1e4, m.force + 1.0))
    assert front.sample(2000 * dt_ns) and front.faults() == {}


def test_front_end_span_and_unreadable_faults(tree):
    sys_root, _ = tree
    fake = FakeIIODevice(sys_root, **ADC16)
    params = SensorParams(sysfs_root=sys_root)
    front = SensorFrontEnd(params, RigParams(), 500.0, open_reader(params))
    good = (0.01, 2e5, 3e5, 1.0)
    _write_measurement(fake, params, good)
    assert front.sample(0)
    assert math.isclose(front.tau, RigParams().area_p * (front.p_p - front.p_n))
    fake.write_raw(params.position_channel, fake.code_for_volts(10.0))   # 60 mm
    assert not front.sample(1) and front.changed
    assert list(front.faults()) == ['position_out_of_span']
    fake.write_raw(params.position_channel, fake.code_for_volts(10.24))  # railed
    fake.write_text(params.pressure_n_channel, '')
    assert not front.sample(2)
    assert set(front.faults()) == {'position_out_of_span', 'pressure_n_unreadable'}
    _write_measurement(fake, params, good)
    assert front.sample(3) and front.faults() == {} and front.changed
    assert front.velocity == 0.0          # the velocity filter restarted after the gap
