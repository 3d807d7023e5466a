"""Helpers for the classrt tests: build, a run configuration, a running classrt process, and a protocol
client over TCP (classhil.protocol is the codec). Imported by the test_classrt_*.py files."""
import os
import re
import select
import socket
import subprocess
import time
from pathlib import Path

from classhil.protocol import (HELLO, PROTOCOL_VERSION, SPEC_DIGEST, FrameDecoder, encode_frame)

ROOT = Path(__file__).resolve().parents[2]
RT = ROOT / "rt_core"
# CLASSRT_EXE runs the tests against another native build (e.g. one with -fsanitize=address,undefined)
NATIVE = Path(os.environ.get("CLASSRT_EXE", RT / "build" / "x86_64-linux-gnu" / "classrt"))
AARCH64 = RT / "build" / "aarch64-linux-gnu" / "classrt"
QEMU = ["qemu-aarch64", "-L", "/usr/aarch64-linux-gnu"]

TLE1 = "1 25544U 98067A   08264.51782528 -.00002182  00000-0 -11606-4 0  2927"
TLE2 = "2 25544  51.6416 247.4627 0006703 130.5360 325.0288 15.72125391563537"


def build(cross=False):
    args = ["make", "--no-print-directory", "-C", str(RT), "classrt"]
    if cross:
        args.append("CROSS=aarch64-linux-gnu-")
    subprocess.run(args, check=True, stdout=subprocess.DEVNULL)
    return AARCH64 if cross else NATIVE


def config_text(**extra):
    """The canonical flat form: the paper's initial attitude on an ISS-like orbit, plus extra keys
    given as key__sub=value (double underscore = dot)."""
    lines = {
        "sim.dt_s": "0.005",
        "sim.duration_s": "0",
        "orbit.tle_line1": f'"{TLE1}"',
        "orbit.tle_line2": f'"{TLE2}"',
        "attitude.q_ib": "[0.836, -0.029, -0.52, -0.173]",
        "attitude.omega_b_rad_s": "[0.0157, -0.00698, -0.0279]",
        "tcp.port": "0",
    }
    for k, v in extra.items():
        lines[k.replace("__", ".")] = v
    return "".join(f"{k} = {v}\n" for k, v in lines.items())


class Classrt:
    """classrt as a subprocess; the TCP port is read from its 'listening on' line."""

    def __init__(self, tmp, args, config=None, exe=None, wrapper=(), env=None):
        self.tmp = Path(tmp)
        cmd = list(wrapper) + [str(exe or NATIVE)]
        if config is not None:
            p = self.tmp / "run.cfg"
            p.write_text(config)
            cmd += ["--config", str(p)]
        cmd += list(args)
        self.errf = open(self.tmp / "classrt.stderr", "w+")
        self.proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=self.errf, text=True,
                                     env=env if env is not None else os.environ.copy())
        line = self.proc.stdout.readline()
        m = re.search(r"listening on ([0-9.]+):(\d+)", line)
        if not m:
            self.proc.wait(10)
            raise RuntimeError(f"classrt did not start: {line!r} {self.stderr()}")
        self.port = int(m.group(2))

    def stderr(self):
        self.errf.flush()
        return (self.tmp / "classrt.stderr").read_text()

    def wait(self, timeout):
        return self.proc.wait(timeout)

    def kill(self):
        if self.proc.poll() is None:
            self.proc.kill()
            self.proc.wait(10)


class Client:
    """A protocol peer on the TCP endpoint."""

    def __init__(self, port, role=0, node_name="pytest", hello=True, host="127.0.0.1"):
        self.sock = socket.create_connection((host, port), timeout=10)
        self.sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        self.dec = FrameDecoder()
        self.pending = []
        self.seq = 0
        if hello:
            self.send(HELLO(protocol_version=PROTOCOL_VERSION, role=role, node_name=node_name,
                            spec_digest=SPEC_DIGEST))

    def send(self, msg, time_us=None):
        msg.seq = self.seq & 0xFFFF
        self.seq += 1
        if time_us is not None:
            msg.time_us = time_us
        self.sock.sendall(encode_frame(msg))

    def send_raw(self, data):
        self.sock.sendall(data)

    def _fill(self, timeout):
        r, _, _ = select.select([self.sock], [], [], timeout)
        if not r:
            return False
        data = self.sock.recv(65536)
        if not data:
            raise EOFError("classrt closed the connection")
        self.pending += self.dec.feed(data)
        return True

    def recv(self, name, timeout=5.0):
        """Next message of that type; messages of other types stay in self.pending, in order."""
        end = time.monotonic() + timeout
        while True:
            for i, m in enumerate(self.pending):
                if type(m).__name__ == name:
                    del self.pending[i]
                    return m
            left = end - time.monotonic()
            if left <= 0:
                raise TimeoutError(f"no {name} within {timeout} s")
            self._fill(left)

    def drain(self, timeout=0.2):
        """Everything received within timeout."""
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            try:
                self._fill(max(0.0, end - time.monotonic()))
            except EOFError:
                break
        out, self.pending = self.pending, []
        return out

    def close(self):
        self.sock.close()


def read_log(path):
    """Messages of a raw framed log, and the decoder counters."""
    dec = FrameDecoder()
    msgs = dec.feed(Path(path).read_bytes())
    return msgs, dec.counters.as_dict()
