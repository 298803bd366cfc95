"""The bridge under load: many clients streaming gaze on loopback while the loop keeps its rate.

    python benchmarks/bench_bridge.py [--clients 50] [--rate 30] [--seconds 20]    (deixis bench bridge)

A PVD session at its 14 Hz runs in this process behind the bridge (``ServedSession``). The
clients run in another process (this file with ``--drive``), one connection each: a client
subscribes to ``/deixis/belief``, advertises ``/deixis/gaze`` and publishes ``rate`` rays a
second at one of the items, ``rate × seconds`` in all, each stamped with the time it was sent.
Measured against the same session at rest (the baseline, in the same process): every ray
sent became one observation in the session, in its client's order (none lost); every belief
reached every client (no step missing between a client's first and last); the loop's steps a
second, its longest gap between steps and its idle time; the latency from a ray's sending to
the step that took it in; this process's memory (RSS before the clients, its peak, after) and
what the bridge still had queued at the end.
"""

from __future__ import annotations

import argparse
import asyncio
import json
import os
import subprocess
import sys
import threading
import time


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


class Tally:
    """A listener that counts what the session took in, per client, without keeping the events."""

    __name__ = "bench"

    def __init__(self):
        self.rays: dict[str, int] = {}
        self.last_stamp: dict[str, float] = {}
        self.out_of_order = 0
        self.latencies: list[float] = []
        self.step_times: list[float] = []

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

        start = now()
        time.sleep(rest_s)
        rest = now()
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
        began, loaded_from = now(), len(tally.step_times)
        while sum(tally.rays.values()) < expected and driver.poll() is None:  # and ends with the last
            time.sleep(0.005)
        ended, loaded_to = now(), len(tally.step_times)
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
        "rest_steps_per_s": (rest[0] - start[0]) / (rest[2] - start[2]),
        "rest_idle": 1 - (rest[1] - start[1]) / (rest[2] - start[2]),
        "steps_per_s": (ended[0] - began[0]) / (ended[2] - began[2]),
        "idle": 1 - (ended[1] - began[1]) / (ended[2] - began[2]),
        "period_ms": 1000 / 14,
        "max_gap_ms": max(gaps) * 1000,
        "latency_mean_ms": sum(latencies) / len(latencies) * 1000,
        "latency_p99_ms": latencies[int(0.99 * (len(latencies) - 1))] * 1000,
        "latency_max_ms": latencies[-1] * 1000,
        "rss_before_mb": before,
        "rss_peak_mb": peak,
        "rss_after_mb": after,
        "queued_bytes": queued,
    }


def report(r: dict) -> None:
    print(f"{r['clients']} clients × {r['rate']:g} rays/s × {r['seconds']:g} s on loopback, PVD at 14 Hz\n")
    print("| what | measured |")
    print("|---|---|")
    print(
        f"| rays sent / taken in by the session | {r['sent']:,} / {r['received']:,} ({r['sources']} clients, out of order {r['out_of_order']}) |"
    )
    print(f"| beliefs received by the clients | {r['beliefs']:,} (steps missing: {r['missing_steps']}) |")
    print(
        f"| loop: steps/s at rest / under load | {r['rest_steps_per_s']:.2f} / {r['steps_per_s']:.2f} (ratio {r['steps_per_s'] / r['rest_steps_per_s']:.3f}) |"
    )
    print(f"| loop: idle at rest / under load | {r['rest_idle']:.1%} / {r['idle']:.1%} |")
    print(f"| loop: longest gap between steps under load | {r['max_gap_ms']:.0f} ms (period {r['period_ms']:.0f} ms) |")
    print(
        f"| ray sent → step that took it in: mean / p99 / max | {r['latency_mean_ms']:.0f} / {r['latency_p99_ms']:.0f} / {r['latency_max_ms']:.0f} ms |"
    )
    print(
        f"| memory (RSS): before / peak / after | {r['rss_before_mb']:.0f} / {r['rss_peak_mb']:.0f} / {r['rss_after_mb']:.0f} MB (queued at the end: {r['queued_bytes']} bytes) |"
    )


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--clients", type=int, default=50)
    parser.add_argument("--rate", type=float, default=30.0)
    parser.add_argument("--seconds", type=float, default=20.0)
    parser.add_argument(
        "--drive", nargs=5, metavar=("URL", "CLIENTS", "RATE", "SECONDS", "SCENE"), help=argparse.SUPPRESS
    )
    args = parser.parse_args(argv)
    if args.drive:
        url, clients, rate, seconds, scene = args.drive
        print(json.dumps(asyncio.run(_drive(url, int(clients), float(rate), float(seconds), json.loads(scene)))))
        return
    report(measure(args.clients, args.rate, args.seconds))


if __name__ == "__main__":
    main()
