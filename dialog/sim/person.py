"""The simulated person: one desired item, a time line of words and rays, answers to questions.

The live ``sim`` input source and the offline trial runner drive the same object:

- ``start_trial(desired, time)``: the person starts asking for ``desired`` at ``time``
  (the onset of the first word, the start of the interaction, 4.4 and 7.4);
- ``observations(until)``: every observation made up to ``until`` and not yet
  returned, stamped with its time and the source ``"sim"``, in time order;
- ``robot_acted(action, time)``: the robot began ``action`` at ``time``. A question
  about item j is read, by the person, as being about k with the feedback kind's
  ``Pr(k | j)`` (docs/model.md §3.3); their gaze goes to k (7.3.2) and, once the question is
  over and after a reaction time, they answer yes or no for k, truthfully with
  ``p_truthful``, through the same error-prone recogniser as every other word;
- ``next_time()``: when the next observation will be made (the live source sleeps
  until then).

The person makes speech, pointing and gaze itself; every other modality the model enables
makes its observations through its plugin's ``Behaviour`` (``dialog.sim.behaviours``), told of
the same trial, actions and readings.

After ``repeat_after_s`` of silence (since their last word or the robot's last
question) the person repeats the request, refined with one more item word, and points
again (4.5: with no feedback "the interaction would come to a standstill"), until the
trial's ``timeout_s``.
"""

from __future__ import annotations

import heapq
import math

import numpy as np

from dialog.actions import PICK, Action
from dialog.model import DialogModel
from dialog.observation import Observation, speech
from dialog.sim.behaviours import Behaviours
from dialog.sim.config import SimulationConfig
from dialog.sim.rays import RayMaker, RayStream
from dialog.sim.speech import Speaker, Spoken


class SimulatedPerson:
    """The ``simple`` person: every participant alike, gaze an oracle at the item (docs/simulation.md)."""

    name = "simple"

    def __init__(self, model: DialogModel, config: SimulationConfig, rng: np.random.Generator):
        self.model, self.config, self.rng = model, config, rng
        world = model.world
        self.speaker = Speaker(world, config)
        spatial = world.spatial
        self.pointing = RayMaker(world, config.gesture, "gesture") if spatial and config.gesture.enabled else None
        self.looking = RayMaker(world, config.gaze, "gaze") if spatial and config.gaze.enabled else None
        self.others = Behaviours(model)  # the modalities it does not make itself (a plugin's nod)
        self.transcript: list[Spoken] = []
        self.readings: list[tuple[Action, int]] = []  # each question and the item the person read it as
        self.desired = -1
        self.done = True

    # the participant and the trial -----------------------------------------------
    def meet(self, rng: np.random.Generator) -> None:
        """A new participant, whose own parameters come from ``rng``; the simple person has none."""

    def start_trial(self, desired: int, time: float) -> None:
        self.desired, self.done = desired, False
        self.transcript, self.readings = [], []
        self._heard: list[tuple[float, int, Observation]] = []  # (time, order, observation) heap
        self._order = 0
        self._rays: list[RayStream] = []  # gestures and fixations, running or to come
        self._speech_end = time
        self._question_end = -math.inf
        self._item_words = 0
        self._gives_up = time + self.config.timeout_s  # no repeats once the trial has timed out (7.4.3)
        self._request(time, first=True)
        if self.others:
            self.others.start_trial(desired, time, self.rng)

    def robot_acted(self, action: Action, time: float) -> None:
        if self.done:
            return
        if action.kind == PICK:
            self.done = True
            return
        if not action.is_question:
            self.others.robot_acted(action, time, None)
            return
        feedback = self.model.feedback[action.kind]
        reading = int(self._choice(feedback.interpretation[action.item]))
        self.readings.append((action, reading))
        self.others.robot_acted(action, time, reading)
        self._attend(reading, time)
        end = time + feedback.duration_s
        self._question_end = max(self._question_end, end)
        a = self.config.answer
        if self.rng.random() >= a.p_respond:
            return
        truthful = self.rng.random() < a.p_truthful
        yes = (reading == self.desired) == truthful
        start = max(end + a.reaction_s, self._speech_end)
        spoken = self._say(self.speaker.answer(yes), start)
        if not yes and self.rng.random() < a.p_refine_after_no:
            self._request(spoken[-1].end, first=False)

    def observations(self, until: float) -> list[Observation]:
        if self.done:
            return []
        while self._repeat_time() <= min(until, self._gives_up):
            self._request(self._repeat_time(), first=False)
        out: list[Observation] = []
        while self._heard and self._heard[0][0] <= until:
            out.append(heapq.heappop(self._heard)[2])
        for segment in self._rays:
            out.extend(segment.frames(until, self.rng))
        self._rays = [s for s in self._rays if s.next_time < s.end]
        out.extend(self.others.observations(until))
        out.sort(key=lambda o: o.time)
        return out

    def next_time(self) -> float:
        """When the next observation is made (inf once the trial is over)."""
        if self.done:
            return math.inf
        repeat = self._repeat_time()
        times = [repeat if repeat <= self._gives_up else math.inf]
        if self._heard:
            times.append(self._heard[0][0])
        times += [s.next_time for s in self._rays if s.next_time < s.end]
        times.append(self.others.next_time())
        return min(times)

    # the person's acts ----------------------------------------------------------
    def _repeat_time(self) -> float:
        return max(self._speech_end, self._question_end) + self.config.repeat_after_s

    def _request(self, start: float, first: bool) -> None:
        request = self.speaker.request(self.desired, first, self._item_words, self.rng)
        self._item_words = request.item_words
        spoken = self._say(request.words, start)
        g = self.config.gesture
        if self.pointing is not None and self.rng.random() < g.p_point:
            stroke = spoken[request.referring].start + g.onset_s
            self._rays.append(self.pointing.segment(self.desired, stroke, g.hold_s, self.rng))
        if self.looking is not None:
            self._look(self.desired, start, self.config.gaze.request_s)

    def _attend(self, reading: int, time: float) -> None:
        """The robot began a question at ``time`` that the person read as about ``reading``: gaze is
        drawn to that item (7.3.2)."""
        if self.looking is not None:
            self._look(reading, time, self.config.gaze.drawn_s)

    def _look(self, item: int, start: float, duration: float) -> None:
        """Fixate ``item`` from ``start``; any fixation still going on then ends there."""
        for segment in self._rays:
            if segment.kind == "gaze":
                segment.end = min(segment.end, start)
        if duration > 0:
            assert self.looking is not None  # only called when gaze is on
            self._rays.append(self.looking.segment(item, start, duration, self.rng))

    def _say(self, words: tuple[tuple[str, str], ...], start: float) -> list[Spoken]:
        spoken = self.speaker.say(words, start, self.rng)
        delay = self.config.speech.asr_delay_s
        for word in spoken:
            if word.heard is not None:
                heapq.heappush(
                    self._heard,
                    (word.end + delay, self._order, speech([word.heard], word.end + delay, "sim", word.start)),
                )
                self._order += 1
        self.transcript.extend(spoken)
        self._speech_end = max(self._speech_end, spoken[-1].end)
        return spoken

    def _choice(self, probs: np.ndarray) -> int:
        cumulative = np.cumsum(probs)
        return min(
            int(np.searchsorted(cumulative, self.rng.random() * cumulative[-1], side="right")),
            len(probs) - 1,
        )
