"""The coach console's cost: its step rate with a client attached, and how fast an instruction takes effect.

    .venv/bin/python benchmarks/console.py [--scenario grf-single-player] [--policy PATH|random] [--seconds 5] [--rounds 6]

Step rate: the env and the policy alone, played by ``marl.play.play`` with no
hook at unlimited speed, against the same env version and policy served by
``lcmsp serve``'s app (uvicorn on a loopback port) at speed "max" with a
WebSocket client attached that reads every message it is sent, as a browser
tab does; like a browser, the client is another process. Both are timed for ``--seconds`` per round, alternating over
``--rounds`` rounds (the machine's load varies); the ratio is of the summed
steps per summed second. ``RESULT console_step_ratio`` is served / alone
(1.0: the console costs nothing).

Instruction latency: the client sends each of a few instructions of the
scenario's dataset and waits for the style event that applies it (TALAR,
translated on the controller's worker thread, swapped in before the next
step); ``RESULT console_instruction_ms`` is the median time from sending to
receiving it, at real-time speed (10 steps a second, as a coach watches).
"""

from __future__ import annotations

import argparse
import json
import multiprocessing
import statistics
import sys
import threading
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from websockets.sync.client import connect  # noqa: E402

from envs.scenarios import get_scenario  # noqa: E402
from lcmsp.console.app import serve  # noqa: E402
from lcmsp.console.live import LiveConfig, LiveMatch  # noqa: E402
from lcmsp.console.messages import Pause, SetSpeed  # noqa: E402
from lcmsp.translator import make_translator  # noqa: E402
from marl.play import Hook, play  # noqa: E402
from marl.policy import load_policy  # noqa: E402
from marl.shipped import find_shipped_policy  # noqa: E402

INSTRUCTIONS = {
    "grf-single-player": ("dribble down the left wing", "shoot from the penalty area", "run to the front third",
                          "stay back in your own half", "go down the right wing and shoot"),
    "grf-two-player": ("pass the ball a lot", "press high up the pitch", "hold the ball", "retreat and defend",
                       "dribble and shoot from the penalty area"),
    "highway": ("drive fast", "slow down and keep your distance", "keep to the left lane", "change lanes often",
                "stay in the right lane and drive slowly"),
}


class _Clock(Hook):
    """Stops the episode at a deadline."""

    def __init__(self, deadline: float) -> None:
        self.deadline = deadline

    def should_stop(self, step: int) -> bool:
        return time.perf_counter() >= self.deadline


def alone(scenario, policy, seconds: float, seed: int) -> tuple[int, float]:
    """Steps the env and policy play alone in ``seconds`` (episodes back to back)."""
    env = scenario.make_env(int(getattr(policy, "env_version", 0)),
                            **scenario.env_kwargs(opponent="builtin_ai" if scenario.opponents else None))
    steps, start = 0, time.perf_counter()
    clock = _Clock(start + seconds)
    try:
        while time.perf_counter() < clock.deadline:
            steps += play(env, policy, [clock], seed=seed + steps).steps
    finally:
        env.close()
    return steps, time.perf_counter() - start


class _Client:
    """A WebSocket client that reads everything it is sent, on a thread, like an open tab."""

    def __init__(self, socket) -> None:
        self.socket = socket
        self.messages = 0
        self.styles: list[tuple[float, dict]] = []
        self._stop = False
        self._thread = threading.Thread(target=self._read, daemon=True)
        self._thread.start()

    def _read(self) -> None:
        while not self._stop:
            try:
                message = json.loads(self.socket.recv(timeout=1.0))
            except TimeoutError:
                continue
            except Exception:
                return
            self.messages += 1
            if message.get("type") in ("style", "error") and message.get("instruction"):
                self.styles.append((time.perf_counter(), message))

    def send(self, message: dict) -> float:
        sent = time.perf_counter()
        self.socket.send(json.dumps(message))
        return sent

    def close(self) -> None:
        self._stop = True
        self._thread.join(timeout=5)


def _read_forever(url: str, count) -> None:
    """A tab in another process: read and parse every message until the server goes."""
    with connect(url, max_size=2 ** 22) as socket:
        for text in socket:
            json.loads(text)
            with count.get_lock():
                count.value += 1


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenario", default="grf-single-player", choices=sorted(INSTRUCTIONS))
    parser.add_argument("--policy", default=None, help="checkpoint or 'random' (default: the shipped policy)")
    parser.add_argument("--seconds", type=float, default=5.0, help="timed seconds per round and side")
    parser.add_argument("--rounds", type=int, default=6)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(argv)

    scenario = get_scenario(args.scenario)
    source = args.policy or str(find_shipped_policy(scenario.name) or "random")
    t0 = time.perf_counter()
    policy = load_policy(source, scenario.name, seed=args.seed)
    translator = make_translator("talar", scenario=scenario.name)
    print(f"{scenario.name}, policy {source}; policy and TALAR loaded in {time.perf_counter() - t0:.1f} s")

    match = LiveMatch(scenario, policy, translator, LiveConfig(seed=args.seed, speed=None))
    server = serve(match, host="127.0.0.1", port=0)
    thread = threading.Thread(target=server.run, daemon=True)
    thread.start()
    while not server.started:
        time.sleep(0.05)
    port = server.servers[0].sockets[0].getsockname()[1]
    url = f"ws://127.0.0.1:{port}/ws"
    spawn = multiprocessing.get_context("spawn")
    received = spawn.Value("l", 0)
    tab = spawn.Process(target=_read_forever, args=(url, received), daemon=True)
    tab.start()
    try:
        alone_steps = alone_s = served_steps = served_s = 0.0
        print(f"{'round':>5}{'alone steps/s':>15}{'served steps/s':>16}{'messages/s':>12}")
        for round_ in range(args.rounds):
            match.command(Pause(True))
            steps, seconds = alone(scenario, policy, args.seconds, args.seed + 1000 * round_)
            alone_steps, alone_s = alone_steps + steps, alone_s + seconds
            before, messages, start = match.steps_played, received.value, time.perf_counter()
            match.command(Pause(False))
            time.sleep(args.seconds)
            match.command(Pause(True))
            seconds = time.perf_counter() - start
            served = match.steps_played - before
            served_steps, served_s = served_steps + served, served_s + seconds
            print(f"{round_:>5}{steps / seconds:>15.1f}{served / seconds:>16.1f}"
                  f"{(received.value - messages) / seconds:>12.1f}")
        ratio = (served_steps / served_s) / (alone_steps / alone_s)
        tab.terminate()
        with connect(url, max_size=2 ** 22) as socket:
            latencies = _instruction_latencies(match, _Client(socket), INSTRUCTIONS[scenario.name])
    finally:
        if tab.is_alive():
            tab.terminate()
        server.should_exit = True
        thread.join(timeout=30)
    print(f"alone {alone_steps / alone_s:.1f} steps/s, served {served_steps / served_s:.1f} steps/s")
    print(f"RESULT console_step_ratio {ratio:.3f}")
    print(f"RESULT console_instruction_ms {statistics.median(latencies):.0f}")
    return 0


def _instruction_latencies(match: LiveMatch, client: _Client, instructions) -> list[float]:
    """Milliseconds from sending each instruction to receiving the style event that applied it, at real time."""
    match.command(SetSpeed(1.0))
    match.command(Pause(False))
    latencies = []
    try:
        for text in instructions:
            seen = len(client.styles)
            sent = client.send({"type": "instruct", "text": text})
            deadline = time.perf_counter() + 60
            while len(client.styles) == seen and time.perf_counter() < deadline:
                time.sleep(0.005)
            if len(client.styles) == seen:
                raise RuntimeError(f"{text!r} was not applied within 60 s")
            arrived, event = client.styles[seen]
            latencies.append((arrived - sent) * 1000.0)
            print(f"  {text!r}: {latencies[-1]:.0f} ms to the client ({event.get('latency_ms') or float('nan'):.0f} ms "
                  "in the server)")
    finally:
        client.close()
    return latencies


if __name__ == "__main__":
    sys.exit(main())
