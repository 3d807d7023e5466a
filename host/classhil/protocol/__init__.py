"""classhil.protocol: the CHP binary protocol, built at import time from protocol/spec/protocol.toml.

    from classhil.protocol import STATE, encode_frame, FrameDecoder
    frame = encode_frame(STATE(q_ib=[1, 0, 0, 0], seq=7, time_us=1_000_000))   # bytes, ends with 0x00
    dec = FrameDecoder()
    msgs = dec.feed(frame)            # -> [STATE(...)]; partial frames are kept for the next feed
    dec.counters.crc, dec.counters.as_dict()   # rejections by reason

Messages: one dataclass per spec message (MESSAGES by name, MESSAGES_BY_ID by id), fields named as in
the spec plus seq (u16) and time_us (u64, simulation time in microseconds).
"""
from .codec import (ENUMS, FLAGS, MAX_FRAME, MAX_PAYLOAD, MAX_RAW, MESSAGES, MESSAGES_BY_ID, PROTOCOL_VERSION,
                    REJECT_REASONS, SPEC, SPEC_DIGEST, DecoderCounters, FrameDecoder, ProtocolError, check_raw,
                    decode_frame, encode_frame)
from .cobs import cobs_decode, cobs_encode

globals().update(MESSAGES)      # the message classes: HELLO, HEARTBEAT, ..., HELMHOLTZ_CAL

__all__ = ["ENUMS", "FLAGS", "MAX_FRAME", "MAX_PAYLOAD", "MAX_RAW", "MESSAGES", "MESSAGES_BY_ID",
           "PROTOCOL_VERSION", "REJECT_REASONS", "SPEC", "SPEC_DIGEST", "DecoderCounters", "FrameDecoder",
           "ProtocolError", "check_raw", "decode_frame", "encode_frame", "cobs_decode", "cobs_encode",
           *MESSAGES]
