#!/usr/bin/env python3
"""Stream a sine to `vdc-master --trajectory stream:SOCKET` (docs/streaming.md).

Standard library only. Connects, reads the arm's pose from the master's STATE lines and
streams q_k(t) = q0_k + h(t) A sin(2 pi f t) to every joint (h: the quintic ramp of the
built-in `--trajectory sine`, so that the two can be compared), with its exact q' and q''.

    tools/vdc_stream/stream_sine.py --socket /tmp/vdc-stream.sock --duration 5

--duration: seconds of streaming, then the client stops sending (and, with --linger, stays
connected, reading, so the master's hold can be seen); it ends early when the master closes
the connection (its run is over). --probe-limit-at T: at stream time T,
one set-point puts joint 1 past its position maximum (the master must refuse it). Prints
every REJECT and every change of the master's mode, and a summary line at the end:
    summary sent N ack N skip N reject N modes waiting,streaming,holding
Exit status: 0, 1 when the master closed or refused the connection, 2 for bad usage.
"""
import argparse
import math
import socket
import sys
import threading
import time

VERSION = 1


def quintic(u):
    """s(u) = 10u^3 - 15u^4 + 6u^5 on [0, 1] and its derivatives by u."""
    if u <= 0.0:
        return 0.0, 0.0, 0.0
    if u >= 1.0:
        return 1.0, 0.0, 0.0
    u2 = u * u
    return (u2 * u * (10.0 - 15.0 * u + 6.0 * u2), 30.0 * u2 * (1.0 - 2.0 * u + u2),
            60.0 * u * (1.0 - 3.0 * u + 2.0 * u2))


def sine(q0, t, amplitude, frequency, ramp):
    """(q, q', q'') of q0 + h(t) A sin(w t), h = s(t / ramp): the built-in sine's formula."""
    w = 2.0 * math.pi * frequency
    s, ds, dds = quintic(t / ramp)
    h1, h2 = ds / ramp, dds / (ramp * ramp)
    sn, cs = math.sin(w * t), math.cos(w * t)
    a = amplitude
    return (q0 + s * a * sn, h1 * a * sn + s * a * w * cs,
            h2 * a * sn + 2.0 * h1 * a * w * cs - s * a * w * w * sn)


class Master:
    """One connection: lines in a reader thread, set-points written from the caller's loop."""

    def __init__(self, path, wait_s):
        until = time.monotonic() + wait_s
        while True:
            self.sock = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
            try:
                self.sock.connect(path)
                break
            except (FileNotFoundError, ConnectionRefusedError):
                self.sock.close()
                if time.monotonic() >= until:
                    raise
                time.sleep(0.02)
        self.lock = threading.Lock()
        self.hello = None
        self.limits = []
        self.state = None  # (mode, t, [q])
        self.modes = []
        self.counts = {"ACK": 0, "SKIP": 0, "REJECT": 0}
        self.rejects = []
        self.error = None
        self.closed = False
        self.sock.sendall(b"VDCSTREAM %d\n" % VERSION)
        threading.Thread(target=self._read, daemon=True).start()

    def _read(self):
        f = self.sock.makefile("rb")
        for raw in f:
            self._line(raw.decode().rstrip("\r\n"))
        with self.lock:
            self.closed = True

    def _line(self, line):
        w = line.split()
        if not w:
            return
        with self.lock:
            if w[0] == "VDCSTREAM":
                kv = dict(zip(w[2::2], w[3::2]))
                self.hello = {k: float(v) for k, v in kv.items()}
            elif w[0] == "LIMIT":
                self.limits.append([float(x) for x in w[2:6]])
            elif w[0] == "STATE":
                self.state = (w[1], float(w[2]), [float(x) for x in w[3:]])
                if not self.modes or self.modes[-1] != w[1]:
                    self.modes.append(w[1])
                    print("state", w[1], "t", w[2], flush=True)
            elif w[0] in self.counts:
                self.counts[w[0]] += 1
                if w[0] == "REJECT":
                    self.rejects.append(line)
                    print(line, flush=True)
            elif w[0] == "ERROR":
                self.error = line
                print(line, flush=True)

    def wait_for_pose(self, timeout_s):
        until = time.monotonic() + timeout_s
        while time.monotonic() < until:
            with self.lock:
                if self.closed:
                    return None
                if self.hello and len(self.limits) == int(self.hello["joints"]) and self.state and self.state[2]:
                    return list(self.state[2])
            time.sleep(0.005)
        return None

    def send(self, seq, t, joints):
        fields = ["SP", str(seq), repr(t)]
        for q, qd, qdd in joints:
            fields += [repr(q), repr(qd), repr(qdd)]
        self.sock.sendall((" ".join(fields) + "\n").encode())


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--socket", required=True, help="the master's stream socket (--trajectory stream:SOCKET)")
    p.add_argument("--wait", type=float, default=30.0, help="seconds to wait for the socket and the arm's pose")
    p.add_argument("--rate", type=float, default=250.0, help="set-points per second (default 250)")
    p.add_argument("--duration", type=float, default=5.0, help="seconds of streaming")
    p.add_argument("--linger", type=float, default=0.0, help="seconds to stay connected after the last set-point")
    p.add_argument("--amplitude", type=float, default=0.2, help="rad (default 0.2, as --sine-amplitude)")
    p.add_argument("--frequency", type=float, default=0.5, help="Hz (default 0.5, as --sine-frequency)")
    p.add_argument("--ramp", type=float, default=1.0, help="quintic amplitude ramp, s (default 1, as --sine-ramp)")
    p.add_argument("--probe-limit-at", type=float, default=None,
                   help="at this stream time, send one set-point with joint 1 0.1 rad past its position maximum")
    a = p.parse_args()
    if not (0.0 < a.rate <= 10000.0) or a.duration < 0.0 or a.ramp <= 0.0 or a.frequency <= 0.0:
        p.error("--rate must be in (0, 10000], --duration >= 0, --ramp and --frequency > 0")

    try:
        m = Master(a.socket, a.wait)
    except OSError as e:
        print("%s: %s" % (a.socket, e), file=sys.stderr)
        return 1
    q0 = m.wait_for_pose(a.wait)
    if q0 is None:
        print("no pose from the master (%s)" % (m.error or "timeout or closed"), file=sys.stderr)
        return 1
    print("pose", " ".join("%.6f" % q for q in q0), "joints", len(q0), flush=True)

    period = 1.0 / a.rate
    seq, start = 0, time.monotonic()
    probed = a.probe_limit_at is None
    try:
        while True:
            t = time.monotonic() - start
            if t > a.duration or m.closed:
                break
            joints = [sine(q, t, a.amplitude, a.frequency, a.ramp) for q in q0]
            if not probed and t >= a.probe_limit_at:
                probed = True
                joints[0] = (m.limits[0][1] + 0.1, 0.0, 0.0)
                print("probe: joint 1 q %.6f rad (maximum %.6f)" % (joints[0][0], m.limits[0][1]), flush=True)
            seq += 1
            m.send(seq, t, joints)
            # Absolute schedule: the next set-point at start + seq * period (no drift).
            time.sleep(max(0.0, start + seq * period - time.monotonic()))
        until = time.monotonic() + a.linger
        while time.monotonic() < until and not m.closed:
            time.sleep(0.01)
    except (BrokenPipeError, ConnectionResetError) as e:
        print("the master closed the connection: %s" % e, file=sys.stderr)
    with m.lock:
        c = m.counts
        print("summary sent %d ack %d skip %d reject %d modes %s" %
              (seq, c["ACK"], c["SKIP"], c["REJECT"], ",".join(m.modes)), flush=True)
    try:
        m.sock.sendall(b"BYE\n")
    except OSError:
        pass
    m.sock.close()
    return 0


if __name__ == "__main__":
    sys.exit(main())
