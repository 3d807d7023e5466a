"""The protocol's C library (classhil._protocol_c, cffi) driven with Python message objects.

Used by the tests that check C against Python, and usable where the C codec is wanted from Python:
    c = CLib(); frame = c.encode(STATE(...)); events = c.decode_stream(c.new_decoder(), data)
"""
from classhil import _cffi

from .codec import MESSAGES, REJECT_REASONS


class CLib:
    """The C library (classhil._protocol_c) with helpers to move messages between Python and C structs."""

    def __init__(self):
        self.ffi, self.lib = _cffi.load("_protocol_c")

    def struct_from(self, msg):
        spec = msg.SPEC
        m = self.ffi.new(f"chp_{spec.name.lower()}_t *")
        for f in spec.fields:
            v = getattr(msg, f.name)
            if f.type == "char":
                b = v.encode("utf-8", "surrogateescape")
                self.ffi.memmove(getattr(m, f.name), b, len(b))
            else:
                setattr(m, f.name, v)
        return m

    def fields_of(self, m, spec):
        out = {}
        for f in spec.fields:
            v = getattr(m, f.name)
            if f.type == "char":
                out[f.name] = bytes(self.ffi.buffer(v)).rstrip(b"\x00").decode("utf-8", "surrogateescape")
            elif f.is_array:
                out[f.name] = list(v)
            else:
                out[f.name] = v
        return out

    def encode(self, msg):
        spec = msg.SPEC
        out = self.ffi.new("uint8_t[]", self.lib.CHP_MAX_FRAME)
        fn = getattr(self.lib, f"chp_{spec.name.lower()}_encode")
        n = fn(self.struct_from(msg), msg.seq, msg.time_us, out, self.lib.CHP_MAX_FRAME)
        assert n > 0, f"C encode of {spec.name} failed: {self.ffi.string(self.lib.chp_status_name(n))}"
        return bytes(self.ffi.buffer(out, n))

    def new_decoder(self):
        d = self.ffi.new("chp_decoder_t *")
        self.lib.chp_decoder_init(d)
        return d

    def decode_stream(self, d, data):
        """Feed data to C decoder d; returns a list of ("frame", message) or (reason, None) events."""
        ffi, lib = self.ffi, self.lib
        buf = ffi.from_buffer(data)
        used = ffi.new("size_t *")
        f = ffi.new("chp_frame_t *")
        pos, events = 0, []
        while pos < len(data):
            r = lib.chp_decoder_feed(d, buf + pos, len(data) - pos, used, f)
            pos += used[0]
            if r == lib.CHP_FRAME:
                events.append(("frame", self.message_of(f)))
            elif r < 0:
                events.append((ffi.string(lib.chp_status_name(r)).decode(), None))
        return events

    def message_of(self, f):
        cls = MESSAGES[self.ffi.string(self.lib.chp_msg_name(f.id)).decode()]
        m = self.ffi.new(f"chp_{cls.SPEC.name.lower()}_t *")
        assert getattr(self.lib, f"chp_{cls.SPEC.name.lower()}_decode")(f, m) == self.lib.CHP_OK
        return cls(seq=f.seq, time_us=f.time_us, **self.fields_of(m, cls.SPEC))

    def counters(self, d):
        lib = self.lib
        """Counters of C decoder d, named as DecoderCounters (rejected[-CHP_E_xxx])."""
        out = {"frames": d.frames}
        for r in REJECT_REASONS:
            out[r] = d.rejected[-getattr(lib, "CHP_E_" + r.upper())]
        return out
