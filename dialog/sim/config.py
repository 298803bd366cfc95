"""The simulated person's parameters: a domain's ``simulation`` section (docs/simulation.md).

Every field says where its default comes from: a section of the thesis, or
"assumption" with the reason. They describe the person, not the robot: they may
differ from the robot's observation models, and none was tuned to make any policy
come out ahead. ``dialog.domain.crossref`` validates a domain's section against
``SimulationConfig`` in phase two, so a broken section is reported with its line.
"""

from __future__ import annotations

from pydantic import BaseModel, ConfigDict, Field, field_validator


class Section(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class RequestConfig(Section):
    """What the person says to ask for an item: a carrier phrase and one to three item words."""

    word_counts: tuple[float, float, float] = Field(
        (0.5, 0.3, 0.2),
        description="Probabilities of naming the item with 1, 2 or 3 of its words. Assumption: "
        "three words is the thesis's planning bound (7.3.2) and one word its planner's sample (4.3.3); "
        "shorter requests are taken to be commoner.",
    )
    zipf_exponent: float = Field(
        1.0,
        ge=0.0,
        description="Word choice: an item's words are drawn without replacement with weight 1/rank^s, "
        "rank the word's place in the item's vocabulary as the domain lists it (the shipped domains put "
        "the noun first). Assumption: Zipf's law for word use; s = 0 draws uniformly.",
    )
    p_deictic_only: float = Field(
        0.2,
        ge=0.0,
        le=1.0,
        description="Probability that a first request names no item word at all ('hand me that') "
        "and leaves the reference to pointing. Thesis 3.4.2: many subjects said 'hand me that' while "
        "pointing (no share given); one in five is our assumption.",
    )
    p_relational: float = Field(
        0.2,
        ge=0.0,
        le=1.0,
        description="Probability that a request adds a spatial phrase naming the nearest item of "
        "another kind ('the spoon next to the bowl'), which the robot's bag of words reads as evidence "
        "for the landmark. Thesis 4.5: 'many users used prepositional phrases'; 3.4.1: 'the onion "
        "beside the garlic'. One in five is our assumption. Spatial layouts only.",
    )
    carrier: str = Field(
        "hand me the",
        description="Words said before the item words (thesis 3.4.2: 'hand me the silver spoon').",
    )
    deictic: str = Field("hand me that", description="A request with no item word (thesis 3.4.2: 'hand me that').")
    relational: str = Field(
        "next to the",
        description="Words before the landmark's noun (thesis 3.4.1: 'next to the garlic').",
    )

    @field_validator("word_counts")
    @classmethod
    def _a_distribution(cls, value: tuple[float, float, float]) -> tuple[float, float, float]:
        if any(p < 0 for p in value) or abs(sum(value) - 1.0) > 1e-9:
            raise ValueError(
                f"word_counts are the probabilities of 1, 2 and 3 words: non-negative, summing to 1 (these sum to {sum(value):g})"
            )
        return value


class SpeechConfig(Section):
    """How words take time and how the speech recogniser corrupts them."""

    words_per_s: float = Field(
        2.5,
        gt=0.0,
        description="Speaking rate. Assumption: conversational English, about 150 words a minute.",
    )
    asr_delay_s: float = Field(
        1.0,
        ge=0.0,
        description="From the end of a spoken word to the robot's receiving it. Thesis 3.4.3: 1.2 s from "
        "the end of a request to the robot's reaction; we give 1.0 s of it to recognition (assumption).",
    )
    word_error_rate: float = Field(
        0.1,
        ge=0.0,
        le=1.0,
        description="Probability that a spoken word is not recognised as itself (deleted or replaced). "
        "Assumption: the thesis gives no rate; 4.5 reports 'yes' repeatedly heard as 'hand'.",
    )
    deletion_share: float = Field(
        0.3,
        ge=0.0,
        le=1.0,
        description="Of the word errors, the share that drop the word (the rest replace it). Assumption.",
    )
    in_vocabulary_share: float = Field(
        0.5,
        ge=0.0,
        le=1.0,
        description="Of the replacements, the share that land on another domain word (an item word or a "
        "response word, uniformly); the rest become an out-of-vocabulary word, which the robot ignores. Assumption.",
    )
    out_of_vocabulary: tuple[str, ...] = Field(
        ("hand", "and", "the", "uh"),
        min_length=1,
        description="Words a replaced word may become when it leaves the vocabulary (thesis 4.5: 'yes' heard as 'hand').",
    )


class RayConfig(Section):
    """A pointing gesture or a gaze: a ray from the person at an item, with angular noise.

    The angular error of a ray is a 2-D offset on the sphere around the true direction:
    an ``aim`` part drawn once per gesture or fixation and held while it lasts, plus a
    ``jitter`` part drawn afresh for every frame, whose size grows with the distance to
    the item. Both are isotropic; ``*_sd`` are RMS angles, so that they mean what the
    robot's σ means (the RMS of its half-normal angle, eq. 4.7).
    """

    enabled: bool = Field(True, description="Whether the person makes these rays at all (and a tracker reports them).")
    origin: str = Field("hand", pattern="^(head|hand|elbow)$", description="The joint the tracker's ray starts at.")
    frame_hz: float = Field(
        14.0,
        gt=0.0,
        description="Rays per second while the gesture or fixation lasts (thesis 3.3: the filter ran at 14 Hz, each step seeing a fresh ray).",
    )
    aim_sd: float = Field(0.04, ge=0.0, description="RMS angle (rad) of the held aiming error. Assumption.")
    jitter_sd_per_m: float = Field(
        0.0225,
        ge=0.0,
        description="RMS angle (rad) of the per-frame tracker noise per metre from the ray's origin to the "
        "item. Assumption; with the aim this makes 0.06 rad at 2 m, PVD's sigma_g (7.3.2).",
    )


class GestureConfig(RayConfig):
    p_point: float = Field(
        0.9,
        ge=0.0,
        le=1.0,
        description="Probability that a request comes with a pointing gesture. Both studies told participants "
        "to use speech and pointing (4.4.2, 7.4.2); one request in ten without is our assumption.",
    )
    onset_s: float = Field(
        0.0,
        ge=0.0,
        description="Start of the pointing stroke after the onset of the first word that refers (an item word, or "
        "'that'). Assumption: the stroke goes with its co-expressive word (McNeill, Hand and Mind, 1992).",
    )
    hold_s: float = Field(
        2.0,
        gt=0.0,
        description="How long the person keeps pointing (chapter 3: gesture is continuous). Assumption.",
    )


class GazeConfig(RayConfig):
    enabled: bool = Field(
        False,
        description="Whether an eye tracker reports the person's gaze (PVD's Magic Leap One, 7.3.3).",
    )
    origin: str = Field("head", pattern="^(head|hand|elbow)$", description="Gaze rays start at the head (7.3.2).")
    aim_sd: float = Field(0.015, ge=0.0, description="RMS angle (rad) of a fixation's held error. Assumption.")
    jitter_sd_per_m: float = Field(
        0.0066,
        ge=0.0,
        description="RMS per-frame angle (rad) per metre. Assumption; with the aim this makes 0.02 rad at 2 m, PVD's sigma_e (7.3.2).",
    )
    request_s: float = Field(
        2.0,
        gt=0.0,
        description="The person looks at the item from the start of each request for this long, then at the robot. Assumption.",
    )
    drawn_s: float = Field(
        1.0,
        ge=0.0,
        description="After a question the person's gaze goes to the item they read it as, for this long (7.3.2: "
        "gaze is drawn to the referenced item, so the robot ignores gaze for 1 s).",
    )


class AnswerConfig(Section):
    """How the person answers a question, by their own reading of it."""

    reaction_s: float = Field(
        0.5,
        ge=0.0,
        description="From the end of the robot's question to the first word of the answer. Assumption.",
    )
    p_respond: float = Field(
        0.95,
        ge=0.0,
        le=1.0,
        description="Probability of answering a question at all. Eq. 4.6's p_l = 0.95; PVD's robot planned "
        "with 0.6 (7.3.2), which we read as a planning choice, not the person's.",
    )
    p_truthful: float = Field(
        0.99,
        ge=0.0,
        le=1.0,
        description="Probability that the answer is right for the person's reading (table 4.1: 0.99; PVD's p_rc: 0.999).",
    )
    p_refine_after_no: float = Field(
        0.5,
        ge=0.0,
        le=1.0,
        description="Probability that a 'no' is followed at once by a refined request ('no, the green marker'). Assumption.",
    )


DEGREE = 0.017453292519943295  # radians


class RealisticGazeConfig(Section):
    """The realistic person's eyes and eye tracker: fixations, saccades, a calibration per person."""

    frame_hz: float = Field(
        30.0,
        gt=0.0,
        description="Eye-tracker rays per second. HoloLens 2 documents gaze data at about 30 Hz (Microsoft, "
        "'Eye tracking on HoloLens 2'); PVD's Magic Leap One gives no rate in the thesis (7.3.3).",
    )
    calibration_sd: float = Field(
        1.5 * DEGREE,
        ge=0.0,
        description="RMS angle (rad) of a person's calibration offset, drawn once per person and held for the "
        "session: HoloLens 2's documented accuracy, 'approximately within 1.5 degrees' around the target "
        "(Microsoft, 'Eye tracking on HoloLens 2'), read as the RMS of the offset (assumption).",
    )
    precision_sd: float = Field(
        0.5 * DEGREE,
        ge=0.0,
        description="RMS angle (rad) of the tracker's noise from frame to frame. Assumption: a third of the "
        "accuracy; the HoloLens 2 page gives no precision.",
    )
    landing_sd: float = Field(
        0.01,
        ge=0.0,
        description="RMS angle (rad) of where a fixation lands on an object around its centre, drawn per "
        "fixation. Assumption: the objects are 2-8 cm wide at about 2 m (0.01-0.04 rad).",
    )
    fixation_mean_s: float = Field(
        0.275,
        gt=0.0,
        description="Mean fixation duration. Rayner (1998), table 1: 275 ms in visual search, 330 ms in scene "
        "perception, 225-250 ms in silent reading.",
    )
    fixation_sd_s: float = Field(
        0.1,
        gt=0.0,
        description="SD of fixation durations (gamma distributed). Assumption: Rayner (1998) reports fixations "
        "from under 100 ms to over 500 ms.",
    )
    saccade_base_s: float = Field(
        0.021,
        ge=0.0,
        description="Saccade duration at zero amplitude: the main sequence, about 2.2 ms a degree plus 21 ms "
        "(Carpenter 1988, Movements of the Eyes); Rayner (1998): a 2-degree saccade takes about 30 ms.",
    )
    saccade_per_degree_s: float = Field(
        0.0022, ge=0.0, description="Saccade duration per degree of amplitude (Carpenter 1988)."
    )
    latency_s: float = Field(
        0.2,
        ge=0.0,
        description="From something to look at appearing (the robot's question) to the saccade towards it: "
        "saccadic reaction times of about 200 ms (Carpenter 1988).",
    )
    eye_voice_s: float = Field(
        0.9,
        ge=0.0,
        description="Speakers fixate an object about 900 ms before they begin its name (Griffin & Bock 2000, "
        "'What the eyes say about speaking', Psychological Science 11: 274-279).",
    )
    p_compare: float = Field(
        0.8,
        ge=0.0,
        le=1.0,
        description="Probability that, before naming the item, the person looks at each other item of its kind "
        "(what the description must tell it from: Brown-Schmidt & Tanenhaus 2006, J. Memory and Language 54: "
        "592-609, speakers fixate the contrast object before a modifier). The rate is an assumption.",
    )


class RealisticGestureConfig(Section):
    """The realistic person's pointing and the skeleton tracker: errors that last a person, a gesture, a moment."""

    frame_hz: float = Field(
        30.0,
        gt=0.0,
        description="Skeleton-tracker rays per second: the Kinect's 30 frames a second (Kinect v1 in 4.3.2 and "
        "v2 in 7.3.3 both stream depth at 30 Hz).",
    )
    person_sd: float = Field(
        0.05,
        ge=0.0,
        description="RMS angle (rad) of a person's own pointing bias, drawn once per person. Pointers aim along "
        "the line from the eye through the fingertip (Henriques & Crawford 2002, J. Neurophysiology 87: "
        "1677-1685), which a ray from the head through the wrist, or from the hand, misses by degrees, and "
        "observers misread pointing systematically (Herbort & Kunde 2016, JEP:HPP 42: 78-89). 0.05 rad "
        "(about 3 degrees) is an assumption of that order.",
    )
    tracker_sd: float = Field(
        0.03,
        ge=0.0,
        description="RMS angle (rad) of the skeleton tracker's error for a person's body, held for the session "
        "(3.4.3: the skeleton drawn 'slightly above the actual location on the body'). Assumption: a 2 cm joint "
        "error over a 0.6 m head-to-wrist baseline.",
    )
    drift_sd: float = Field(
        0.015,
        ge=0.0,
        description="RMS angle (rad) of the slow drift of a held gesture around its aim (an Ornstein-Uhlenbeck "
        "process). Assumption.",
    )
    drift_s: float = Field(0.5, gt=0.0, description="Time constant (s) of the drift. Assumption.")


class RealisticConfig(Section):
    """What only the realistic person uses; it shares every other section with the simple one."""

    gaze: RealisticGazeConfig = Field(default_factory=RealisticGazeConfig)
    gesture: RealisticGestureConfig = Field(default_factory=RealisticGestureConfig)


class SimulationConfig(Section):
    """The simulated person of a domain (docs/simulation.md)."""

    request: RequestConfig = Field(default_factory=RequestConfig)
    speech: SpeechConfig = Field(default_factory=SpeechConfig)
    gesture: GestureConfig = Field(default_factory=GestureConfig)
    gaze: GazeConfig = Field(default_factory=GazeConfig)
    answer: AnswerConfig = Field(default_factory=AnswerConfig)
    realistic: RealisticConfig = Field(default_factory=RealisticConfig)
    repeat_after_s: float = Field(
        3.0,
        gt=0.0,
        description="Silence (after the person's last word or the robot's last question) after which the person "
        "repeats and refines the request. Assumption; 4.5: with no feedback 'the interaction would come to a standstill'.",
    )
    timeout_s: float = Field(
        30.0,
        gt=0.0,
        description="A trial with no pick after this long times out and counts as wrong (7.4.3).",
    )
