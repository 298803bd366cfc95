"""The bridge under load: many clients streaming gaze on loopback while the loop keeps its rate.

    python benchmarks/bench_bridge.py [--clients 50] [--rate 30] [--seconds 20] [--quick] [--json]    (deixis bench bridge)

A PVD session at its 14 Hz runs in this process behind the bridge (``ServedSession``). The
clients run in another process (this file with ``--drive``), one connection each: a client
subscribes to ``/deixis/belief``, advertises ``/deixis/gaze`` and publishes ``rate`` rays a
second at one of the items, ``rate × seconds`` in all, each stamped with the time it was sent.
Measured against the same session at rest (the baseline, in the same process): every ray
sent became one observation in the session, in its client's order (none lost); every belief
reached every client (no step missing between a client's first and last); the loop's steps a
second (its time updates, one a period, and the measurement updates of rays that came between),
its longest gap between steps and its idle time; the latency from a ray's sending to
the step that took it in; this process's memory (RSS before the clients, its peak, after) and
what the bridge still had queued at the end.
"""

from __future__ import annotations

import asyncio
import json
import os
import subprocess
import sys
import threading
import time
from pathlib import Path

if __package__ in (None, ""):  # run as a script from a checkout, or by `deixis bench`
    sys.path.insert(0, str(Path(__file__).resolve().parent.parent))
    sys.path.insert(0, str(Path(__file__).resolve().parent))

from harness import FULL, Budget, cli, row


# the clients (another process: only the standard library and websockets) ------------------
async def _client(url: str, head: list[float], target: list[float], rate: float, count: int, start: float):
    from websockets.asyncio.client import connect

    loop = asyncio.get_running_loop()
    steps: list[int] = []
    statuses: list[str] = []
    direction = {"x": target[0] - head[0], "y": target[1] - head[1], "z": target[2] - head[2]}
    async with connect(url, proxy=None, open_timeout=30, max_size=2**20) as ws:

        async def read() -> None:
            async for frame in ws:
                message = json.loads(frame)
                if message.get("op") == "publish" and message["topic"] == "/deixis/belief":
                    steps.append(message["msg"]["step"])
                elif message.get("op") == "status":
                    statuses.append(message["msg"])

        reader = asyncio.create_task(read())
        await ws.send(json.dumps({"op": "subscribe", "topic": "/deixis/belief", "type": "deixis_msgs/Belief"}))
        await ws.send(json.dumps({"op": "advertise", "topic": "/deixis/gaze", "type": "deixis_msgs/Ray"}))
        due = start
        for _ in range(count):
            await asyncio.sleep(max(0.0, due - loop.time()))
            now = time.time()
            stamp = {"sec": int(now), "nanosec": int((now % 1) * 1e9)}
            ray = {"direction": direction, "header": {"stamp": stamp}}
            await ws.send(json.dumps({"op": "publish", "topic": "/deixis/gaze", "msg": ray}))
            due += 1.0 / rate
        await asyncio.sleep(1.5)  # the last rays reach the session, and the beliefs of those steps come back
        reader.cancel()
    gaps = sum(b - a - 1 for a, b in zip(steps, steps[1:], strict=False) if b > a + 1)
    return {"sent": count, "beliefs": len(steps), "missing_steps": gaps, "statuses": statuses[:3]}


async def _drive(url: str, clients: int, rate: float, seconds: float, scene: dict) -> list[dict]:
    head = scene["head"]
    items = scene["items"]
    start = asyncio.get_running_loop().time() + 2.0  # every client connected first
    count = round(rate * seconds)
    # the clients start spread over one period, each at one item, the items in turn
    tasks = [_client(url, head, items[k % len(items)], rate, count, start + k / clients / rate) for k in range(clients)]
    return await asyncio.gather(*tasks)


# the session (this process) -----------------------------------------------------------------
def rss_mb() -> float:
    """This process's resident memory now (Linux /proc), in MB."""
    with open("/proc/self/status") as status:
        for line in status:
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024
    return float("nan")


def per_second(times: list[float]) -> float:
    """Steps a second from the steps' own times: counting steps in a window of the clock is off
    by up to one step either way (a 1.5 s window at 14 Hz holds 20 to 22), the times are not."""
    return (len(times) - 1) / (times[-1] - times[0]) if len(times) > 1 else float("nan")


class Tally:
    """A listener that counts what the session took in, per client, without keeping the events."""

    __name__ = "bench"

    def __init__(self):
        self.rays: dict[str, int] = {}
        self.last_stamp: dict[str, float] = {}
        self.out_of_order = 0
        self.latencies: list[float] = []
        self.step_times: list[float] = []
        self.period_times: list[float] = []  # the steps that made their period's time update

    def __call__(self, record):
        if record["event"] == "observation":
            observation = record["observation"]
            source, stamp = observation["source"], observation["data"].get("stamp")
            self.rays[source] = self.rays.get(source, 0) + 1
            if stamp is not None:
                if stamp <= self.last_stamp.get(source, -1.0):
                    self.out_of_order += 1
                self.last_stamp[source] = stamp
                self.latencies.append(time.time() - stamp)
        elif record["event"] == "belief":
            self.step_times.append(time.monotonic())
            if record.get("time_update", True):
                self.period_times.append(self.step_times[-1])


def measure(clients: int = 50, rate: float = 30.0, seconds: float = 20.0, rest_s: float = 2.0) -> dict:
    from dialog.session.setup import SessionSettings
    from plugins.bridge.embed import ServedSession

    tally = Tally()
    expected = clients * round(rate * seconds)
    with ServedSession(SessionSettings("pvd", inputs=[]), [tally]) as served:
        session, world = served.session, served.session.model.world
        stats = session.stats

        def now() -> tuple[int, float, float]:
            return stats.steps, stats.busy_s, session.clock()

        start, rested_from = now(), len(tally.period_times)
        time.sleep(rest_s)
        rest, rested_to = now(), len(tally.period_times)
        before = rss_mb()
        scene = {"head": list(world.head), "items": [list(p) for p in world.positions]}
        command = [sys.executable, os.path.abspath(__file__), "--drive", served.server.socket_url]
        command += [str(clients), str(rate), str(seconds), json.dumps(scene)]
        driver = subprocess.Popen(command, stdout=subprocess.PIPE, text=True)
        peak, sampling = before, threading.Event()

        def sample() -> None:
            nonlocal peak
            while not sampling.wait(0.25):
                peak = max(peak, rss_mb())

        sampler = threading.Thread(target=sample, daemon=True)
        sampler.start()
        while not tally.rays and driver.poll() is None:  # the load begins with the first ray
            time.sleep(0.005)
        began, loaded_from, periods_from = now(), len(tally.step_times), len(tally.period_times)
        while sum(tally.rays.values()) < expected and driver.poll() is None:  # and ends with the last
            time.sleep(0.005)
        ended, loaded_to, periods_to = now(), len(tally.step_times), len(tally.period_times)
        out, _ = driver.communicate(timeout=seconds + 120)
        sampling.set()
        sampler.join()
        after = rss_mb()
        queued = sum(c.queued_bytes for c in served.server.hub.clients.values()) if served.server.hub else 0
    results = json.loads(out)
    loaded = tally.step_times[loaded_from:loaded_to]
    gaps = [b - a for a, b in zip(loaded, loaded[1:], strict=False)]
    latencies = sorted(tally.latencies)
    sent = sum(r["sent"] for r in results)
    return {
        "clients": clients,
        "rate": rate,
        "seconds": seconds,
        "sent": sent,
        "received": sum(tally.rays.values()),
        "sources": len(tally.rays),
        "per_source": sorted(set(tally.rays.values())),
        "out_of_order": tally.out_of_order,
        "beliefs": sum(r["beliefs"] for r in results),
        "missing_steps": sum(r["missing_steps"] for r in results),
        "statuses": [s for r in results for s in r["statuses"]],
        "rest_steps_per_s": per_second(tally.period_times[rested_from:rested_to]),
        "rest_idle": 1 - (rest[1] - start[1]) / (rest[2] - start[2]),
        "steps_per_s": (ended[0] - began[0]) / (ended[2] - began[2]),
        "periods_per_s": per_second(tally.period_times[periods_from:periods_to]),
        "idle": 1 - (ended[1] - began[1]) / (ended[2] - began[2]),
        "period_ms": 1000 / 14,
        "max_gap_ms": max(gaps) * 1000,
        "latency_mean_ms": sum(latencies) / len(latencies) * 1000,
        "latency_min_ms": latencies[0] * 1000,
        "latency_median_ms": latencies[len(latencies) // 2] * 1000,
        "latency_p99_ms": latencies[int(0.99 * (len(latencies) - 1))] * 1000,
        "latency_max_ms": latencies[-1] * 1000,
        "rss_before_mb": before,
        "rss_peak_mb": peak,
        "rss_after_mb": after,
        "queued_bytes": queued,
    }


def results(
    budget: Budget = FULL, clients: int | None = None, rate: float = 30.0, seconds: float | None = None
) -> list[dict]:
    clients = clients or int(budget.scaled(50, 10))
    seconds = seconds or budget.scaled(20.0, 1.5)
    r = measure(clients, rate, seconds, rest_s=budget.scaled(2.0, 0.5))
    load = f"{clients} clients × {rate:g} rays/s"
    facts = {key: value for key, value in r.items() if key not in ("statuses", "seconds")}
    latency = [r["latency_min_ms"] / 1000, r["latency_median_ms"] / 1000, r["latency_max_ms"] / 1000]
    return [
        row(
            f"bridge: ray sent → the step that took it in, {load}",
            6,
            "ray",
            latency,
            repeats=r["received"],
            load_s=r["seconds"],
            **facts,
        ),
        row(
            f"bridge: the loop's step under load, {load}",
            6,
            "loop step",
            [1 / r["steps_per_s"]],
            "the loop at rest",
            [1 / r["rest_steps_per_s"]],
            idle=r["idle"],
            rest_idle=r["rest_idle"],
        ),
    ]


def table(rows: list[dict]) -> str:
    r = rows[0]
    lines = [f"{r['clients']} clients × {r['rate']:g} rays/s × {r['load_s']:g} s on loopback, PVD at 14 Hz", ""]
    lines += ["| what | measured |", "|---|---|"]
    lines.append(
        f"| rays sent / taken in by the session | {r['sent']:,} / {r['received']:,} ({r['sources']} clients, out of order {r['out_of_order']}) |"
    )
    lines.append(f"| beliefs received by the clients | {r['beliefs']:,} (steps missing: {r['missing_steps']}) |")
    lines.append(
        f"| loop: steps/s at rest / under load | {r['rest_steps_per_s']:.2f} / {r['steps_per_s']:.2f} (time updates under load: {r['periods_per_s']:.2f}/s) |"
    )
    lines.append(f"| loop: idle at rest / under load | {r['rest_idle']:.1%} / {r['idle']:.1%} |")
    lines.append(
        f"| loop: longest gap between steps under load | {r['max_gap_ms']:.0f} ms (period {r['period_ms']:.0f} ms) |"
    )
    lines.append(
        f"| ray sent → step that took it in: mean / p99 / max | {r['latency_mean_ms']:.0f} / {r['latency_p99_ms']:.0f} / {r['latency_max_ms']:.0f} ms |"
    )
    lines.append(
        f"| memory (RSS): before / peak / after | {r['rss_before_mb']:.0f} / {r['rss_peak_mb']:.0f} / {r['rss_after_mb']:.0f} MB (queued at the end: {r['queued_bytes']} bytes) |"
    )
    return "\n".join(lines)


def add_arguments(parser) -> None:
    parser.add_argument("--clients", type=int, default=None, help="clients (default 50, quick 10)")
    parser.add_argument("--rate", type=float, default=30.0, help="rays a second per client")
    parser.add_argument("--seconds", type=float, default=None, help="seconds of load (default 20, quick 1.5)")


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    if argv[:1] == ["--drive"]:  # the clients' process
        url, clients, rate, seconds, scene = argv[1:6]
        print(json.dumps(asyncio.run(_drive(url, int(clients), float(rate), float(seconds), json.loads(scene)))))
        return 0
    return cli(__doc__, results, table, argv, add_arguments)


if __name__ == "__main__":
    sys.exit(main())
