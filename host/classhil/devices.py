"""`classhil devices`: the serial ports present and what answers HELLO on each.

Each port is opened at the given baud rate; HELLO (role controller) is sent every 0.5 s until a HELLO
comes back or the timeout passes (an Arduino resets when its port is opened and needs ~1.5 s to boot).
The answer is described: the peer's role, name and whether it was built from the same protocol spec;
bytes that are not protocol frames, or silence, are reported as such. Ports are probed at 250000 baud by
default (the Arduinos' rate, firmware/avr_common/fw_link.h); given several rates, each is tried in turn
until a classhil HELLO comes back.
"""
import math
import time

NODE_NAME = "classhil-devices"     # our HELLO's node name: a HELLO carrying it is our own, echoed
ECHO = "the port echoes what is sent (TX looped to RX, or a terminal echo): not a classhil device"


def check_timeout(timeout_s, name="--timeout"):
    """A wait must be a finite number of seconds > 0 (ValueError naming the option otherwise)."""
    if isinstance(timeout_s, bool) or not isinstance(timeout_s, (int, float)) or not math.isfinite(timeout_s) \
            or not timeout_s > 0:
        raise ValueError(f"{name} {timeout_s!r}: give the seconds to wait for a HELLO reply, a finite number > 0 "
                         "(an Arduino needs about 1.5 s to boot after its port is opened)")
    return float(timeout_s)


def _ports():
    from serial.tools import list_ports
    return sorted(p.device for p in list_ports.comports())


DEFAULT_BAUD = 250000


def probe(port, baud=DEFAULT_BAUD, timeout_s=2.5):
    """Returns a dict: port, ok (a CHP peer of our spec answered), answer (one line for people)."""
    import serial
    from classhil import protocol as P
    check_timeout(timeout_s, "timeout_s")
    try:
        ser = serial.Serial(port, baudrate=baud, timeout=0.05, write_timeout=1.0)
    except (serial.SerialException, OSError, ValueError) as e:
        why = getattr(e, "strerror", None) or str(e)
        return {"port": port, "ok": False, "answer": f"cannot open: {why}"}
    dec = P.FrameDecoder()
    junk = 0
    try:
        hello = P.encode_frame(P.HELLO(protocol_version=P.PROTOCOL_VERSION, role=int(P.ENUMS["role"]["controller"]),
                                       node_name=NODE_NAME, spec_digest=P.SPEC_DIGEST))
        sent, received = bytearray(), bytearray()
        end = time.monotonic() + timeout_s
        next_send = 0.0
        while time.monotonic() < end:
            if time.monotonic() >= next_send:
                ser.write(hello)
                sent += hello
                next_send = time.monotonic() + 0.5
            data = ser.read(512)
            if not data:
                continue
            received += data
            for m in dec.feed(data):
                if type(m).__name__ == "HELLO":
                    if m.node_name == NODE_NAME or _is_echo(received, sent):
                        return {"port": port, "ok": False, "answer": ECHO}
                    return _describe(port, m, P)
            junk += len(data)
        if junk and _is_echo(received, sent):
            return {"port": port, "ok": False, "answer": ECHO}
    except (serial.SerialException, OSError) as e:
        return {"port": port, "ok": False, "answer": f"I/O error: {e}"}
    finally:
        ser.close()
    if junk:
        return {"port": port, "ok": False,
                "answer": f"answers, but not with a classhil HELLO ({junk} bytes, no valid frame at {baud} baud: "
                          "wrong baud rate or not a classhil device)"}
    return {"port": port, "ok": False, "answer": f"no answer within {timeout_s:g} s"}


def _is_echo(received, sent):
    """Everything that came back so far is byte for byte what we sent (a loop, not a peer)."""
    return len(received) > 0 and bytes(received) == bytes(sent[:len(received)])


def _describe(port, m, P):
    role = P.ENUMS["role"](m.role).name if m.role in set(int(r) for r in P.ENUMS["role"]) else f"role {m.role}"
    same = m.spec_digest == P.SPEC_DIGEST and m.protocol_version == P.PROTOCOL_VERSION
    text = f"{role} '{m.node_name}' (protocol {m.protocol_version}, spec {m.spec_digest:08x})"
    if not same:
        text += f": built from another protocol spec (ours {P.PROTOCOL_VERSION}/{P.SPEC_DIGEST:08x}), rebuild its firmware"
    return {"port": port, "ok": same, "answer": text, "role": role, "name": m.node_name}


def probe_rates(port, bauds=(DEFAULT_BAUD,), timeout_s=2.5):
    """probe() at each rate in turn, stopping at the first classhil HELLO (or at a port that cannot be
    opened); otherwise the answers at every rate, one after another."""
    answers = []
    for b in bauds:
        r = probe(port, b, timeout_s)
        if "role" in r or r["answer"].startswith("cannot open"):
            if len(bauds) > 1 and "role" in r:
                r["answer"] += f" at {b} baud"
            return r
        answers.append(r if len(bauds) == 1 else dict(r, answer=f"{b} baud: {r['answer']}"))
    if len(answers) == 1:
        return answers[0]
    return {"port": port, "ok": False, "answer": "; ".join(a["answer"] for a in answers)}


def list_devices(ports=None, baud=DEFAULT_BAUD, timeout_s=2.5):
    """baud: one rate or a list of rates to try on each port."""
    timeout_s = check_timeout(timeout_s)
    bauds = tuple(baud) if isinstance(baud, (list, tuple)) else (baud,)
    return [probe_rates(p, bauds, timeout_s) for p in (ports or _ports())]
