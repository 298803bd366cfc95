"""The peer, in the same run: pomdp_py's POMCP on the same FETCH model, beside sparse sampling
and Perseus, through the same simulated episodes.

    python benchmarks/bench_peer.py [--episodes 200] [--quick] [--json]      (pip install -e '.[bench]')

pomdp_py (the H2R lab's POMDP library, PyPI ``pomdp-py``) gets FETCH ported to its interfaces
(``FetchState``, ``FetchAction``, ``FetchObservation`` and the four models below), built from our
compiled model: the same items, actions (wait, pick, point), rewards, discount and observation
model. Its observations are made discrete for its search tree, since POMCP branches on
observations and a continuous ray would never recur: the utterance's word class (the one-word
utterances of thesis 4.3.3, the language modality's own listed outcomes), the item a pointing
ray is nearest to (or none; tabulated from 4,000 rays per item sampled by the gesture modality)
and the answer (yes, no or nothing, the response modality's listed outcomes).

Every planner is driven through the same episodes by ``dialog.evaluate.simulate_return`` (the
POMDP's own generative model: the same desired items and, while they act alike, the same
observations) with the same exact belief filter; POMCP plans at each decision from particles
drawn from that belief (a fresh tree each decision: POMCP's own particle update would run out
of particles at the first ray it did not simulate). Measured: decision time, discounted return,
accuracy and questions asked per episode.
"""

from __future__ import annotations

import bisect
import math
import random
import sys
import time
from collections.abc import Sequence
from pathlib import Path

if __package__ in (None, ""):  # run as a script from a checkout, or by `deixis bench`
    sys.path.insert(0, str(Path(__file__).resolve().parent.parent))
    sys.path.insert(0, str(Path(__file__).resolve().parent))

import numpy as np
from harness import FULL, Budget, cli, row

from dialog.actions import PICK, WAIT
from dialog.context import BatchContext, StepContext
from dialog.domain import load_domain
from dialog.evaluate import simulate_return
from dialog.model import compile_model
from dialog.pomdp import Pomdp, compile_pomdp
from dialog.solver import Decision, Policy, solver_policy

RAYS_PER_ITEM = 4000
PARTICLES = 1000
MAX_DEPTH = 10
BUDGETS = (100, 1000, 10000)  # POMCP simulations per decision


class Tables:
    """FETCH's observation model, discrete, as cumulative distributions per desired item: the
    word class, the item a ray is nearest to (0: no ray), and the answer in the reply to each
    question (0 nothing, 1 yes, 2 no) and with none pending."""

    def __init__(self, pomdp: Pomdp, seed: int = 0):
        model, n = pomdp.model, pomdp.n
        self.n = n
        no_question = BatchContext.repeat(StepContext(), 1, pomdp.kinds)
        language = model.modalities["language"].discrete_outcomes(no_question)
        self.words = _cumulative(np.broadcast_to(language.probability, (1, *language.probability.shape[1:]))[0])
        response = model.modalities["response"]
        self.questions = [a for a, action in enumerate(pomdp.actions) if action.is_question]
        self.answers = {}
        for a in [-1, *self.questions]:
            if a < 0:
                batch = no_question
            else:
                action = pomdp.actions[a]
                batch = BatchContext(
                    pomdp.kinds, np.array([pomdp.kinds.index(action.kind)]), np.array([action.item]), np.array([0.0])
                )
            outcomes = response.discrete_outcomes(batch)
            self.answers[a] = _cumulative(np.broadcast_to(outcomes.probability, (1, 3, n))[0])
        self.rays = self._ray_table(model, np.random.default_rng(seed))

    def _ray_table(self, model, rng) -> list[list[float]]:
        """P(nearest item | desired), by sampling the gesture modality's rays (no ray: key 0)."""
        gesture = model.modalities["gesture"]
        counts = np.zeros((self.n + 1, self.n))
        for desired in range(self.n):
            for _ in range(RAYS_PER_ITEM):
                observations = gesture.sample(desired, StepContext(), rng)
                if not observations:
                    counts[0, desired] += 1
                    continue
                row_ = gesture.log_likelihood(observations, StepContext())
                counts[1 + int(np.argmax(row_)), desired] += 1
        return _cumulative(counts / counts.sum(axis=0, keepdims=True))

    def observe(self, state) -> tuple[int, int, int]:
        i, u = state.desired, random.random
        answers = self.answers[state.asked if state.fresh else -1]
        return (bisect.bisect(self.words[i], u()), bisect.bisect(self.rays[i], u()), bisect.bisect(answers[i], u()))


def _cumulative(probability: np.ndarray) -> list[list[float]]:
    """Per item (column), the cumulative distribution over the outcomes (rows), as lists."""
    cumulative = np.cumsum(probability, axis=0)
    cumulative[-1] = 1.0
    return [list(cumulative[:-1, i]) for i in range(probability.shape[1])]


def pomdp_py_models(pomdp: Pomdp, tables: Tables):
    """FETCH in pomdp_py's terms: states, actions, observations and the four models."""
    import pomdp_py

    class FetchState(pomdp_py.State):
        """i_d, the last question (an action index, -1: none), whether it was just asked, and
        whether the trial has ended with a pick."""

        def __init__(self, desired: int, asked: int = -1, fresh: bool = False, done: bool = False):
            self.desired, self.asked, self.fresh, self.done = desired, asked, fresh, done
            self._key = (desired, asked, fresh, done)

        def __hash__(self):
            return hash(self._key)

        def __eq__(self, other):
            return isinstance(other, FetchState) and self._key == other._key

    class FetchAction(pomdp_py.Action):
        def __init__(self, index: int):
            self.index = index

        def __hash__(self):
            return self.index

        def __eq__(self, other):
            return isinstance(other, FetchAction) and self.index == other.index

    class FetchObservation(pomdp_py.Observation):
        def __init__(self, key: tuple[int, int, int] | None):
            self.key = key

        def __hash__(self):
            return hash(self.key)

        def __eq__(self, other):
            return isinstance(other, FetchObservation) and self.key == other.key

    kinds = [action.kind for action in pomdp.actions]
    items = [action.item for action in pomdp.actions]
    rewards = pomdp.reward_matrix
    ended = FetchObservation(None)

    class Transition(pomdp_py.TransitionModel):
        def sample(self, state, action):
            if state.done or kinds[action.index] == PICK:
                return FetchState(state.desired, state.asked, False, True)
            if kinds[action.index] == WAIT:
                return FetchState(state.desired, state.asked, False)
            return FetchState(state.desired, action.index, True)

    class Observe(pomdp_py.ObservationModel):
        def sample(self, next_state, action):
            return ended if next_state.done else FetchObservation(tables.observe(next_state))

    class Reward(pomdp_py.RewardModel):
        def sample(self, state, action, next_state):
            return 0.0 if state.done else float(rewards[action.index, state.desired])

    actions = [FetchAction(a) for a in range(len(pomdp.actions))]

    class Rollout(pomdp_py.RolloutPolicy):
        def get_all_actions(self, state=None, history=None):
            return actions

        def rollout(self, state, history=None):
            return random.choice(actions)

        def sample(self, state):
            return random.choice(actions)

    return FetchState, Transition(), Observe(), Reward(), Rollout(), items


class PomcpPolicy(Policy):
    """pomdp_py's POMCP as a Deixis policy: each decision, ``PARTICLES`` states drawn from the
    belief (with the known question), a fresh tree of ``sims`` simulations."""

    def __init__(self, pomdp: Pomdp, tables: Tables, sims: int, exploration: float, seed: int = 0):
        import pomdp_py

        self.pomdp_py, self.pomdp, self.sims, self.exploration = pomdp_py, pomdp, sims, exploration
        self.State, self.transition, self.observation, self.reward, self.rollout, _ = pomdp_py_models(pomdp, tables)
        self.rng = np.random.default_rng(seed)

    def reseed(self, rng: np.random.Generator) -> None:
        self.rng = rng

    def decide(self, belief, ctx: StepContext) -> Decision:
        p = self.pomdp
        asked, fresh = -1, False
        if ctx.question is not None:
            asked = next(
                a
                for a, action in enumerate(p.actions)
                if action.kind == ctx.question.kind and action.item == ctx.question.item
            )
            fresh = ctx.since_question == 0.0
        return Decision(p.actions[self._plan(belief.probs, asked, fresh)[0]])

    def _plan(self, probs: np.ndarray, asked: int = -1, fresh: bool = False) -> tuple[int, dict[int, float]]:
        """The action index POMCP chooses from particles of ``probs``, and its root's value of each action."""
        random.seed(int(self.rng.integers(2**32)))
        desired = self.rng.choice(self.pomdp.n, size=PARTICLES, p=probs)
        particles = self.pomdp_py.Particles([self.State(int(i), asked, fresh) for i in desired])
        agent = self.pomdp_py.Agent(particles, self.rollout, self.transition, self.observation, self.reward)
        planner = self.pomdp_py.POMCP(
            max_depth=MAX_DEPTH,
            discount_factor=self.pomdp.discount,
            num_sims=self.sims,
            exploration_const=self.exploration,
            rollout_policy=self.rollout,
        )
        chosen = planner.plan(agent).index
        return chosen, {action.index: agent.tree[action].value for action in agent.tree.children}

    def first_root(self, plans: int = 5) -> dict[str, float]:
        """What POMCP's root makes of the episode's first decision, taken before anything is
        observed (the uniform belief), over ``plans`` fresh trees: the mean value of its best
        pick and of waiting, and how often it picks."""
        kinds = [action.kind for action in self.pomdp.actions]
        wait = kinds.index(WAIT)
        picks, best_pick, waits = 0, [], []
        for _ in range(plans):
            chosen, values = self._plan(np.full(self.pomdp.n, 1.0 / self.pomdp.n))
            picks += kinds[chosen] == PICK
            best_pick.append(max(v for a, v in values.items() if kinds[a] == PICK))
            waits.append(values[wait])
        return {
            "first_root_pick_value": float(np.mean(best_pick)),
            "first_root_wait_value": float(np.mean(waits)),
            "first_root_picks": picks / plans,
        }


class Counted(Policy):
    """Wraps a policy: times its decisions and counts its questions."""

    def __init__(self, policy: Policy):
        self.policy, self.seconds, self.decisions, self.questions = policy, [], 0, 0

    def decide(self, belief, ctx):
        began = time.perf_counter()
        decision = self.policy.decide(belief, ctx)
        self.seconds.append(time.perf_counter() - began)
        self.decisions += 1
        self.questions += decision.action.is_question
        return decision


def run(pomdp: Pomdp, name: str, policy: Policy, episodes: int, seed: int, settings: str, **extra) -> dict:
    counted = Counted(policy)
    returns = simulate_return(pomdp, counted, episodes, seed)
    return row(
        f"peer: {name}, FETCH ambiguous",
        pomdp.n,
        "decision",
        counted.seconds,
        planner=name,
        settings=settings,
        episodes=episodes,
        return_mean=returns.mean,
        return_stderr=returns.stderr,
        accuracy=returns.accuracy,
        questions_per_episode=counted.questions / episodes,
        decisions_per_episode=counted.decisions / episodes,
        **extra,
    )


def results(budget: Budget = FULL, episodes: int | None = None, seed: int = 1) -> list[dict]:
    episodes = episodes or int(budget.scaled(200, 20))
    pomdp = compile_pomdp(compile_model(load_domain("fetch"), "ambiguous"))
    began = time.perf_counter()
    perseus = solver_policy(pomdp, "perseus", {}, 0)
    solved_s = time.perf_counter() - began
    rows = [
        run(pomdp, "sparse sampling", solver_policy(pomdp, "sparse-sampling", {}, 0), episodes, seed, "d = 2, n = 10"),
        run(pomdp, "perseus", perseus, episodes, seed, "default options, seed 0", solve_s=solved_s),
    ]
    try:
        import pomdp_py  # noqa: F401
    except ImportError:
        print("bench peer: pomdp_py is not installed (pip install -e '.[bench]'): POMCP left out", file=sys.stderr)
        return rows
    tables = Tables(pomdp)
    spread = float(pomdp.reward_correct - pomdp.reward_wrong)  # UCB's constant at the rewards' range
    sims = BUDGETS[:2] if budget.quick else BUDGETS
    for count in sims:
        runs = episodes if count < 10000 else max(1, episodes // 4)
        settings = f"{count} simulations, c = {spread:g}, depth {MAX_DEPTH}, {PARTICLES} particles, random rollout"
        policy = PomcpPolicy(pomdp, tables, count, spread, seed)
        measured = run(
            pomdp,
            f"pomdp_py POMCP {count}",
            policy,
            runs,
            seed,
            settings,
            vary="sims",
            x=count,
            series="POMCP decision",
        )
        rows.append(measured | policy.first_root())
    default = PomcpPolicy(pomdp, tables, 1000, math.sqrt(2), seed)
    settings = (
        f"1000 simulations, c = √2 (pomdp_py's default), depth {MAX_DEPTH}, {PARTICLES} particles, random rollout"
    )
    rows.append(run(pomdp, "pomdp_py POMCP 1000, c = √2", default, episodes, seed, settings, sims=1000))
    return rows


def table(rows: list[dict]) -> str:
    lines = [
        "FETCH ambiguous, every modality streamed; the same episodes (dialog.evaluate.simulate_return, seed 1)",
        "",
        "| planner | settings | decision ms (median) | return (± s.e.) | accuracy | questions / episode "
        "| decisions / episode | episodes |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        lines.append(
            f"| {r['planner']} | {r['settings']} | {r['median_s'] * 1000:.3f} | {r['return_mean']:.3f} ± {r['return_stderr']:.3f} | "
            f"{r['accuracy']:.1%} | {r['questions_per_episode']:.2f} | {r['decisions_per_episode']:.2f} | {r['episodes']} |"
        )
    roots = [r for r in rows if "first_root_pick_value" in r]
    if roots:
        lines += ["", "POMCP's root at an episode's first decision (before anything is observed: the uniform belief):"]
        lines += [
            f"- {r['planner']}: best pick {r['first_root_pick_value']:.2f}, wait {r['first_root_wait_value']:.2f}, "
            f"picks in {r['first_root_picks']:.0%} of fresh trees"
            for r in roots
        ]
    return "\n".join(lines)


def add_arguments(parser) -> None:
    parser.add_argument("--episodes", type=int, default=None, help="episodes per planner (default 200, quick 20)")
    parser.add_argument("--seed", type=int, default=1, help="seed of the simulated episodes")


def main(argv: Sequence[str] | None = None) -> int:
    return cli(__doc__, results, table, argv, add_arguments)


if __name__ == "__main__":
    sys.exit(main())
