"""Live cueing on the wall clock: UDP telemetry in, one streamer cycle per control period.

Each cycle reads every datagram that has arrived (:class:`UdpSource`), cues each (in
:class:`CueSession`: checked, washed out, limited, submitted), then steps the streamer and sleeps
to the next period. Silence longer than ``[cueing] timeout_s`` sends the platform to neutral;
the end (``duration``, an interrupt, a failing socket) sends it to neutral and runs the stream
to rest.
"""

from __future__ import annotations

import time

import numpy as np

from .run import CueResult, CueSession
from .udp import UdpSource

__all__ = ["run_live"]


def run_live(session: CueSession, source: UdpSource, duration: float) -> tuple[CueResult, np.ndarray]:
    """Run ``session`` on ``source`` for ``duration`` seconds of wall clock.

    Returns
    -------
    result : CueResult
    latency : ndarray, shape (k,)
        For each accepted datagram, the time from its arrival to its cue being submitted [s].
    """
    period = session.s.period
    session.restart_clock = True  # on the wall clock: a game that restarts its session is followed again
    latency = []
    start = time.perf_counter()
    k = 0
    try:
        while time.perf_counter() - start < duration:
            for arrived, item in source.poll():
                if session.offer(item):
                    latency.append(time.perf_counter() - arrived)
            session.step()
            k += 1
            slack = start + k * period - time.perf_counter()
            if slack > 0:
                time.sleep(slack)
    except KeyboardInterrupt:
        pass
    finally:
        source.close()
    return session.result(session.settle()), np.array(latency)
