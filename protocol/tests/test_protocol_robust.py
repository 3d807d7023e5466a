"""Robustness of both decoders: random bytes, truncation, bit flips, oversize frames, every split point.

A decoder must never raise, never return a message that was not sent, count every rejected frame under
one reason, and resynchronise at the next 0x00. The C decoder is run side by side and must report the same
events (frame or reason, in order) as the Python one."""
import random

from hypothesis import HealthCheck, given, settings, strategies as st

from classhil.protocol import MAX_RAW, MESSAGES_BY_ID, REJECT_REASONS, FrameDecoder, encode_frame
from classhil.protocol.vectors import load_vectors, same, vector_message

VECTORS = load_vectors()
MSGS = [vector_message(v) for v in VECTORS]
FRAMES = [bytes.fromhex(v["frame_hex"]) for v in VECTORS]
SETTINGS = settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])


def py_events(data, dec=None):
    dec = dec or FrameDecoder()
    before = dec.counters.as_dict()
    msgs = dec.feed(data)
    return msgs, {k: v - before[k] for k, v in dec.counters.as_dict().items()}


def segments(data):
    """Number of non-empty 0x00-terminated segments: each must be exactly one accepted or rejected frame."""
    return sum(1 for s in data.split(b"\x00")[:-1] if s)


def assert_sent(msgs):
    """Every returned message is one of the messages that were encoded (nothing corrupted gets through)."""
    for m in msgs:
        assert any(type(m) is type(s) and same(list(vars(m).values()), list(vars(s).values())) for s in MSGS), m


def check_both(clib, data):
    msgs, counts = py_events(data)
    assert counts["frames"] + sum(counts[r] for r in REJECT_REASONS) == segments(data)
    assert_sent(msgs)
    cev = clib.decode_stream(clib.new_decoder(), data)
    assert [k for k, _ in cev].count("frame") == len(msgs)
    assert sum(1 for k, _ in cev if k != "frame") == sum(counts[r] for r in REJECT_REASONS)
    for m, c in zip(msgs, [m for k, m in cev if k == "frame"]):
        assert same(list(vars(m).values()), list(vars(c).values()))
    ccount = {}
    for k, _ in cev:
        ccount[k] = ccount.get(k, 0) + 1
    for r in REJECT_REASONS:
        assert ccount.get(r, 0) == counts[r], (r, ccount, counts)
    return msgs, counts


@SETTINGS
@given(st.binary(max_size=2000))
def test_random_bytes(clib, data):
    check_both(clib, data)


frame_idx = st.integers(0, len(FRAMES) - 1)


@SETTINGS
@given(st.lists(frame_idx, min_size=1, max_size=6), st.data())
def test_bit_flips_are_rejected_and_counted(clib, picks, data):
    stream = bytearray(b"".join(FRAMES[i] for i in picks))
    pos = data.draw(st.integers(0, len(stream) - 1))
    bit = data.draw(st.integers(0, 7))
    stream[pos] ^= 1 << bit
    msgs, counts = check_both(clib, bytes(stream))
    # CRC-16 catches every single-bit error: at most the frames not touched come through
    assert len(msgs) <= len(picks) - 1 or stream[pos] == 0 and len(msgs) <= len(picks)


@SETTINGS
@given(st.lists(frame_idx, min_size=1, max_size=4), st.data())
def test_truncated_frames_then_resync(clib, picks, data):
    stream = b""
    for i in picks:
        f = FRAMES[i]
        cut = data.draw(st.integers(1, len(f) - 2))   # f[:len(f)-1] would be whole
        stream += f[:cut] + b"\x00" + f     # a truncated copy, then the whole frame
    msgs, counts = check_both(clib, stream)
    assert len(msgs) == len(picks)           # every whole frame after a truncation is received
    assert counts["frames"] == len(picks)
    assert sum(counts[r] for r in REJECT_REASONS) == len(picks)


@SETTINGS
@given(st.integers(MAX_RAW - 20, 1200), st.integers(0, len(FRAMES) - 1), st.randoms())
def test_oversize_frames_are_counted_as_overflow(clib, n, i, rnd):
    body = rnd.randbytes(n).replace(b"\x00", b"\x01")
    stream = body + b"\x00" + FRAMES[i]
    msgs, counts = check_both(clib, stream)
    assert len(msgs) == 1
    if n > MAX_RAW + MAX_RAW // 254 + 1:
        assert counts["overflow"] == 1


def test_every_split_point_of_every_vector(clib):
    """Each frame cut into two feeds at every byte boundary decodes to the same message (Python and C)."""
    for msg, frame in zip(MSGS, FRAMES):
        for cut in range(len(frame) + 1):
            dec = FrameDecoder()
            got = dec.feed(frame[:cut]) + dec.feed(frame[cut:])
            assert len(got) == 1 and same(list(vars(got[0]).values()), list(vars(msg).values()))
            d = clib.new_decoder()
            cev = clib.decode_stream(d, frame[:cut]) + clib.decode_stream(d, frame[cut:])
            assert len(cev) == 1 and cev[0][0] == "frame"


def test_byte_at_a_time_stream_with_noise():
    rnd = random.Random(1)
    stream, sent = b"", []
    for _ in range(200):
        k = rnd.randrange(len(FRAMES))
        if rnd.random() < 0.3:
            stream += bytes(rnd.randrange(256) for _ in range(rnd.randrange(1, 40))) + b"\x00"
        stream += FRAMES[k]
        sent.append(MSGS[k])
    dec = FrameDecoder()
    got = []
    for b in stream:
        got += dec.feed(bytes([b]))
    assert len(got) == len(sent)
    for g, s in zip(got, sent):
        assert same(list(vars(g).values()), list(vars(s).values()))
    assert dec.counters.rejected > 0


def test_each_reason_is_reachable_and_named():
    from classhil.protocol import STOP
    good = encode_frame(STOP(reason=1))
    cases = {
        "cobs": b"\x05\x01\x02\x00",
        "short": b"\x03\x01\x02\x00",
        "unknown_id": encode_frame(STOP(reason=1)).replace(b"\x0d", b"\xfe", 1),  # id byte 13 -> 254
        "crc": good[:-3] + bytes([good[-3] ^ 0x10]) + good[-2:],
        "overflow": b"\xff" * 400 + b"\x00",
    }
    import classhil.protocol.cobs as cobs
    raw = cobs.cobs_decode(good[:-1], 999)[0]
    cases["length"] = cobs.cobs_encode(raw[:1] + b"\x02" + raw[2:]) + b"\x00"
    for reason, frame in cases.items():
        dec = FrameDecoder()
        assert dec.feed(frame) == []
        assert getattr(dec.counters, reason) == 1 and dec.counters.rejected == 1, (reason, dec.counters)
        assert dec.last_error.reason == reason and str(dec.last_error)


def test_small_decoder_buffer_counts_big_frames_as_overflow():
    from classhil.protocol import SENSOR, STATE
    dec = FrameDecoder(rx_buf_size=64)
    got = dec.feed(encode_frame(STATE()) + encode_frame(SENSOR(sensor_id=2)))
    assert [type(m).__name__ for m in got] == ["SENSOR"] and dec.counters.overflow == 1


def expected_reason(raw, limit=MAX_RAW):
    """The verdict for a COBS-correct frame with a correct CRC, straight from the README's check order."""
    n = len(raw)
    if n + 2 > limit:
        return "overflow"
    if n < 12:
        return "short"
    if raw[0] not in MESSAGES_BY_ID:
        return "unknown_id"
    if raw[1] != n - 12 or raw[1] != MESSAGES_BY_ID[raw[0]].SPEC.payload_size:
        return "length"
    return "frame"


ids = st.sampled_from(sorted(MESSAGES_BY_ID) + [0, 5, 255])     # every known id and some unknown ones


@SETTINGS
@given(ids, st.data())
def test_frames_with_valid_crc_but_bad_header(clib, mid, data):
    """Valid COBS and CRC, arbitrary length byte and size: both decoders give the README's verdict."""
    import struct
    from classhil.protocol import cobs_encode
    from classhil.protocol.schema import crc16_ccitt
    size = MESSAGES_BY_ID[mid].SPEC.payload_size if mid in MESSAGES_BY_ID else 10
    n = data.draw(st.sampled_from([0, 1, 11, 12, 12 + size - 1, 12 + size, 12 + size + 1, 268, 269]))
    length = data.draw(st.sampled_from([size, n - 12 if n >= 12 else 0, data.draw(st.integers(0, 255))]))
    raw = bytes([mid, length & 0xFF]) + data.draw(st.binary(min_size=max(n - 2, 0), max_size=max(n - 2, 0)))
    raw = raw[:n]
    seed = MESSAGES_BY_ID[mid].SPEC.schema_hash if mid in MESSAGES_BY_ID else 0
    frame = cobs_encode(raw + struct.pack("<H", crc16_ccitt(raw, seed))) + b"\x00"
    want = expected_reason(raw)
    msgs, counts = py_events(frame)
    got = "frame" if msgs else next(r for r in REJECT_REASONS if counts[r])
    assert got == want
    cev = clib.decode_stream(clib.new_decoder(), frame)
    assert [k for k, _ in cev] == [want]
    if want == "frame":
        assert msgs[0].seq == int.from_bytes(raw[2:4], "little") and same(
            list(vars(msgs[0]).values()), list(vars(cev[0][1]).values()))
