"""Golden vectors: Python and the C library encode every vector to exactly its bytes and decode it back."""
import pytest

from classhil.protocol import MESSAGES, FrameDecoder, decode_frame, encode_frame

from classhil.protocol.vectors import load_vectors, same, vector_message

VECTORS = load_vectors()
IDS = [v["path"] for v in VECTORS]


def test_every_message_has_edge_case_vectors():
    cases = {}
    for v in VECTORS:
        cases.setdefault(v["message"], set()).add(v["case"])
    assert set(cases) == set(MESSAGES)
    for name, cls in MESSAGES.items():
        want = {"zero", "typical", "max", "min"}
        if any(f.type in ("f32", "f64") for f in cls.SPEC.fields):
            want.add("special")
        assert want <= cases[name], f"{name}: missing vector cases {want - cases[name]}"


@pytest.mark.parametrize("vec", VECTORS, ids=IDS)
def test_python_encodes_and_decodes_vector(vec):
    msg = vector_message(vec)
    frame = bytes.fromhex(vec["frame_hex"])
    assert encode_frame(msg).hex() == vec["frame_hex"]
    back = decode_frame(frame)
    assert type(back) is type(msg)
    assert same(list(vars(back).values()), list(vars(msg).values())), (back, msg)
    dec = FrameDecoder()
    got = dec.feed(frame)
    assert len(got) == 1 and same(list(vars(got[0]).values()), list(vars(msg).values()))
    assert dec.counters.frames == 1 and dec.counters.rejected == 0


@pytest.mark.parametrize("vec", VECTORS, ids=IDS)
def test_c_encodes_and_decodes_vector(vec, clib):
    msg = vector_message(vec)
    assert clib.encode(msg).hex() == vec["frame_hex"]
    d = clib.new_decoder()
    events = clib.decode_stream(d, bytes.fromhex(vec["frame_hex"]))
    assert len(events) == 1 and events[0][0] == "frame"
    back = events[0][1]
    assert same(list(vars(back).values()), list(vars(msg).values())), (back, msg)
    assert clib.counters(d) == {"frames": 1, "cobs": 0, "short": 0, "unknown_id": 0, "length": 0, "crc": 0,
                                "overflow": 0}


def test_all_vectors_as_one_stream_in_c_and_python(clib):
    stream = b"".join(bytes.fromhex(v["frame_hex"]) for v in VECTORS)
    py = FrameDecoder().feed(stream)
    c = clib.decode_stream(clib.new_decoder(), stream)
    assert len(py) == len(c) == len(VECTORS)
    for v, p, (kind, cm) in zip(VECTORS, py, c):
        assert kind == "frame" and p.SPEC.name == cm.SPEC.name == v["message"]
        assert same(list(vars(p).values()), list(vars(cm).values()))
