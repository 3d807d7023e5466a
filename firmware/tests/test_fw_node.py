"""Protocol side of the sensor emulators (firmware/lib/fw_node): frames encoded by the Python codec
(classhil.protocol, built from protocol/spec/protocol.toml) are fed byte by byte to the C node,
which must apply TRUTH, SENSOR_CONFIG and FAULT to the chip exactly as the spec describes."""
import pytest

from classhil.protocol import FAULT, HELLO, SENSOR, SENSOR_CONFIG, TRUTH, FrameDecoder, encode_frame

GAUSS = 1e-4
MAG, GYRO = 0, 1


@pytest.fixture
def node(fw, i2c_factory):
    ffi, lib = fw
    cfg = ffi.new("sm_config_t *")
    lib.sm_config_default(cfg, 1.0, -32768, 32767)
    d = ffi.new("fw_lis3mdl_t *")
    assert lib.fw_lis3mdl_init(d, 0x1C, cfg) == 0
    n = ffi.new("fw_node_t *")
    lib.fw_lis3mdl_bind(d, n, 3)
    bus = i2c_factory(lib.fw_lis3mdl_regmap(d))
    bus.write(0x20, [0x1C])  # 80 Hz
    bus.write(0x22, [0x00])  # continuous
    return d, n, bus


def feed(fw, n, frame, local_us=0):
    _, lib = fw
    results = [lib.fw_node_rx(n, b, local_us, fw[0].NULL) for b in frame]
    done = [r for r in results if r != lib.FW_NODE_NONE]
    assert len(done) <= 1
    return done[0] if done else lib.FW_NODE_NONE


def xyz(bus):
    b = bus.read(0x28 | 0x80, 6)
    v = [b[i] | b[i + 1] << 8 for i in (0, 2, 4)]
    return [x - 65536 if x & 0x8000 else x for x in v]


def config_msg(**kw):
    base = dict(sensor_id=3, kind=MAG, bias=[0.0] * 3, scale=[0.0] * 3,
                misalignment=[1.0, 0, 0, 0, 1.0, 0, 0, 0, 1.0], noise_sd=[0.0] * 3, full_scale=4 * GAUSS,
                odr_hz=0.0, latency_us=0, seed=1, i2c_address=0x1C, seq=1, time_us=0)
    base.update(kw)
    return SENSOR_CONFIG(**base)


def test_truth_reaches_registers_and_syncs_clock(fw, node):
    ffi, lib = fw
    d, n, bus = node
    f = encode_frame(TRUTH(sensor_id=3, kind=MAG, value=[0.5 * GAUSS, -0.3 * GAUSS, 1.0 * GAUSS],
                           sample_time_us=2_000_000, seq=1, time_us=2_000_000))
    assert feed(fw, n, f, local_us=777) == lib.FW_NODE_TRUTH
    assert n.clock.synced and n.clock.sim_ref_us == 2_000_000 and n.clock.local_ref_us == 777  # us_per_byte 0
    assert lib.fw_simclock_now(ffi.addressof(n.clock), 777 + 12_500) == 2_012_500
    lib.fw_lis3mdl_tick(d, 2_000_000)
    assert xyz(bus) == [3421, -2053, 6842]  # -2052.6 rounds to -2053


def test_other_sensor_id_and_wrong_kind(fw, node):
    ffi, lib = fw
    d, n, bus = node
    other = encode_frame(TRUTH(sensor_id=4, kind=MAG, value=[1e-4] * 3, sample_time_us=0, seq=1, time_us=0))
    assert feed(fw, n, other) == lib.FW_NODE_OTHER
    wrong = encode_frame(TRUTH(sensor_id=3, kind=GYRO, value=[1.0] * 3, sample_time_us=0, seq=2, time_us=0))
    assert feed(fw, n, wrong) == lib.FW_NODE_REFUSED and n.n_refused == 1 and n.last_error == lib.SM_E_ARG
    assert feed(fw, n, encode_frame(HELLO(protocol_version=1, role=0, node_name=b"x", spec_digest=0))) == lib.FW_NODE_OTHER


def test_corrupted_frame_rejected_then_resync(fw, node):
    ffi, lib = fw
    d, n, bus = node
    f = bytearray(encode_frame(TRUTH(sensor_id=3, kind=MAG, value=[1e-4] * 3, sample_time_us=10, seq=1, time_us=10)))
    f[5] ^= 0x40
    assert feed(fw, n, bytes(f)) == lib.FW_NODE_REJECTED
    good = encode_frame(TRUTH(sensor_id=3, kind=MAG, value=[1e-4] * 3, sample_time_us=10, seq=2, time_us=10))
    assert feed(fw, n, good) == lib.FW_NODE_TRUTH


def test_sensor_config_applies_bias_and_address(fw, node):
    ffi, lib = fw
    d, n, bus = node
    assert feed(fw, n, encode_frame(config_msg(bias=[0.1 * GAUSS, 0.0, -0.2 * GAUSS]))) == lib.FW_NODE_CONFIG
    assert feed(fw, n, encode_frame(config_msg(i2c_address=0x1E, bias=[0.1 * GAUSS, 0.0, -0.2 * GAUSS]))) \
        == lib.FW_NODE_ADDRESS
    assert n.i2c_address == 0x1E
    lib.fw_lis3mdl_push_truth(d, 0, [0.0, 0.0, 0.0])
    lib.fw_lis3mdl_tick(d, 0)
    assert xyz(bus) == [684, 0, -1368]
    assert lib.fw_lis3mdl_odr_period_us(d) == 12_500  # the chip's ODR stays the register's
    bad = config_msg(noise_sd=[-1.0, 0.0, 0.0])
    assert feed(fw, n, encode_frame(bad)) == lib.FW_NODE_REFUSED and n.last_error == lib.SM_E_NOISE


def test_fault_command_over_protocol(fw, node):
    ffi, lib = fw
    d, n, bus = node
    feed(fw, n, encode_frame(TRUTH(sensor_id=3, kind=MAG, value=[0.5 * GAUSS, 0.0, 0.0],
                                   sample_time_us=0, seq=1, time_us=0)))
    stuck = FAULT(sensor_id=255, kind=1, axis_mask=0b010, value=[0.0, 1.0 * GAUSS, 0.0], factor=1.0,
                  start_us=25_000, duration_us=25_000, seq=2, time_us=0)
    assert feed(fw, n, encode_frame(stuck)) == lib.FW_NODE_FAULT
    seen = {}
    for t in (0, 12_500, 25_000, 37_500, 50_000):
        lib.fw_lis3mdl_tick(d, t)
        seen[t] = xyz(bus)
    assert seen[12_500] == [3421, 0, 0] and seen[25_000] == [3421, 6842, 0]
    assert seen[37_500] == [3421, 6842, 0] and seen[50_000] == [3421, 0, 0]


def test_sensor_and_hello_frames_decode_in_python(fw, node):
    ffi, lib = fw
    d, n, bus = node
    buf = ffi.new("uint8_t[300]")
    k = lib.fw_node_sensor_frame(n, [1, -2, 32767], 0x05, 123_456, 9, buf, 300)
    assert k > 0
    k2 = lib.fw_node_hello_frame(3, b"lis3mdl", 10, 0, buf + k, 300 - k)
    msgs = FrameDecoder().feed(bytes(ffi.buffer(buf, k + k2)))
    assert isinstance(msgs[0], SENSOR) and msgs[0].raw == [1, -2, 32767] and msgs[0].status == 5
    assert msgs[0].sample_time_us == 123_456 and msgs[0].sensor_id == 3 and msgs[0].seq == 9
    assert isinstance(msgs[1], HELLO) and msgs[1].role == 3 and msgs[1].node_name.rstrip("\0") == "lis3mdl"


def test_clock_compensates_serial_transfer_and_is_monotonic(fw, node):
    ffi, lib = fw
    d, n, bus = node
    n.us_per_byte = 10  # 1 Mbaud, 8N1
    f = encode_frame(TRUTH(sensor_id=3, kind=MAG, value=[0.0] * 3, sample_time_us=1_000_000, seq=1, time_us=0))
    assert len(f) == 38  # the size fw_node assumes: header 12 + payload 22 + CRC 2 + COBS 1 + delimiter 1
    assert feed(fw, n, f, local_us=5_000) == lib.FW_NODE_TRUTH
    clk = ffi.addressof(n.clock)
    assert lib.fw_simclock_now(clk, 5_000) == 1_000_380
    assert lib.fw_simclock_now(clk, 6_000) == 1_001_380
    f2 = encode_frame(TRUTH(sensor_id=3, kind=MAG, value=[0.0] * 3, sample_time_us=1_000_500, seq=2, time_us=0))
    feed(fw, n, f2, local_us=6_100)  # a stamp behind the running estimate: the clock does not step back
    assert lib.fw_simclock_now(clk, 6_100) == 1_001_380  # held at the last estimate, then the new stamp rules
    assert lib.fw_simclock_now(clk, 7_000) == 1_001_780


def test_a_gap_in_the_byte_stream_rejects_the_frame_instead_of_splicing(fw, node):
    """Two identical TRUTH frames with exactly one frame's worth of bytes lost in between decode as one
    valid frame (that is what COBS + CRC see); with the loss marked (fw_decoder_mark_loss, as the
    sketches do for a byte the UART ring could not keep) the piece is rejected and counted as
    overflow, and the next whole frame is accepted again."""
    ffi, lib = fw
    d, n, bus = node
    f = encode_frame(TRUTH(sensor_id=3, kind=MAG, value=[1e-5, 0.0, 0.0], sample_time_us=1000, seq=1, time_us=0))
    k = 17
    spliced = f[:k] + f[k:]            # head of the first + tail of the second: byte-identical to f
    assert feed(fw, n, spliced) == lib.FW_NODE_TRUTH       # undetectable without the loss mark
    for b in f[:k]:
        lib.fw_node_rx(n, b, 0, ffi.NULL)
    lib.fw_decoder_mark_loss(lib.fw_node_decoder(n))       # 38 bytes lost here
    res = [lib.fw_node_rx(n, b, 0, ffi.NULL) for b in f[k:]]
    assert [r for r in res if r != lib.FW_NODE_NONE] == [lib.FW_NODE_REJECTED]
    assert lib.fw_node_rejected(n, 6) == 1                 # -CHP_E_OVERFLOW
    # a gap right after a delimiter: the next frame (missing its start) is rejected too, then all is well
    lib.fw_decoder_mark_loss(lib.fw_node_decoder(n))
    assert [r for r in (lib.fw_node_rx(n, b, 0, ffi.NULL) for b in f[5:]) if r != lib.FW_NODE_NONE] == \
        [lib.FW_NODE_REJECTED]
    assert feed(fw, n, f) == lib.FW_NODE_TRUTH
    assert lib.fw_node_rejected(n, 6) == 2


def test_a_frame_of_the_wrong_length_is_rejected(fw, node):
    """Every message has a fixed size: a frame that lost bytes without a COBS error fails the length check."""
    ffi, lib = fw
    d, n, bus = node
    f = encode_frame(TRUTH(sensor_id=3, kind=MAG, value=[1.0, 2.0, 3.0], sample_time_us=1000, seq=1, time_us=0))
    short = f[:20] + f[21:]
    res = [lib.fw_node_rx(n, b, 0, ffi.NULL) for b in short]
    assert res[-1] == lib.FW_NODE_REJECTED
    assert sum(lib.fw_node_rejected(n, r) for r in range(1, 7)) == 1


def test_every_fault_kind_over_protocol(fw, node):
    """Bias step, noise increase and dropout (stuck: above) as FAULT frames through the node, each in
    its window [start, start + duration) of sample times, then cleared by a clear FAULT."""
    import numpy as np
    ffi, lib = fw
    d, n, bus = node
    sd = 2e-3 * GAUSS  # 13.7 LSB at 4 gauss
    assert feed(fw, n, encode_frame(config_msg(noise_sd=[sd, sd, sd], seed=77))) == lib.FW_NODE_CONFIG
    feed(fw, n, encode_frame(TRUTH(sensor_id=3, kind=MAG, value=[0.5 * GAUSS, 0.0, 0.0],
                                   sample_time_us=0, seq=1, time_us=0)))
    P = 12_500
    frames = [FAULT(sensor_id=3, kind=2, axis_mask=0b001, value=[0.25 * GAUSS, 0.0, 0.0], factor=1.0,
                    start_us=100 * P, duration_us=100 * P, seq=2, time_us=0),      # bias step, samples 100..199
              FAULT(sensor_id=3, kind=3, axis_mask=0b100, value=[0.0] * 3, factor=10.0,
                    start_us=200 * P, duration_us=100 * P, seq=3, time_us=0),      # noise x10 on z, 200..299
              FAULT(sensor_id=255, kind=4, axis_mask=0b111, value=[0.0] * 3, factor=1.0,
                    start_us=300 * P, duration_us=10 * P, seq=4, time_us=0)]       # dropout, 300..309
    for f in frames:
        assert feed(fw, n, encode_frame(f)) == lib.FW_NODE_FAULT
    rows, new = [], []
    for k in range(400):
        lib.fw_lis3mdl_tick(d, k * P)
        new.append(bool(bus.read1(0x27) & 0x08))
        rows.append(xyz(bus))
    x = np.array(rows, dtype=float)
    lsb_sd = sd / (GAUSS / 6842)
    se = 4 * lsb_sd / np.sqrt(100)
    assert abs(x[:100, 0].mean() - 3421) < se and abs(x[100:200, 0].mean() - 3421 * 1.5) < se  # +0.25 G
    assert abs(x[200:300, 0].mean() - 3421) < se
    r = x[200:300, 2].std(ddof=1) / x[:200, 2].std(ddof=1)
    assert 10 * 0.7 < r < 10 / 0.7, r                                  # chi-square band, ~100 dof each
    assert np.all(x[300:310] == x[299])                                 # dropout: the last sample held
    assert abs(x[310:, 2].std(ddof=1) / lsb_sd - 1) < 0.3               # nominal noise after the windows
    assert not any(new[300:310]) and all(new[310:400]) and all(new[:300])  # dropout: no new data
    clear = FAULT(sensor_id=3, kind=0, axis_mask=0, value=[0.0] * 3, factor=1.0, start_us=0, duration_us=0,
                  seq=5, time_us=0)
    assert feed(fw, n, encode_frame(clear)) == lib.FW_NODE_FAULT
