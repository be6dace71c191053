"""Simulated subjects: a reproducible population of mixed sexes, sizes and motion styles.

:func:`simulated_subjects` draws a population from one seed:

* names ``"s01"``, ``"s02"``, ... (two digits at least: ``"s100"`` follows ``"s99"``);
* sex alternates, female first (``s01`` female, ``s02`` male, ...), so every
  population of two or more holds both sexes;
* each subject's stature percentile is drawn uniformly in
  :data:`PERCENTILE_RANGE` ([5, 95]) and the body is
  ``Anthropometry.from_percentile(percentile, sex)``;
* the motion style is drawn uniformly in :data:`STYLE_RANGES` (doffsim
  choices: speed x0.8-1.2, pauses 0.1-0.4 s, hand-target noise 2-8 mm,
  tremor 0.002-0.008 rad);
* the draws come from ``np.random.default_rng(seed)``, five uniform doubles
  per subject in subject order (percentile, speed, pause, noise, tremor),
  and each subject's own seed is the first 32-bit word of its child of
  ``np.random.SeedSequence(seed).spawn(n)``.

Both streams give subject k the same values whatever n is, so a larger
population extends a smaller one (subject k does not change when n grows).

Each simulated subject's doffing behaviour (a technique per item and its
face touches) is drawn from ``models/human/behaviour.csv`` with the subject's
own seed (:func:`doffsim.demo.behaviour.draw_behaviour`, its own random
stream); a ``p<percentile>-<sex>`` subject is clean (the guideline
techniques, no events), like its nominal style.
"""

from __future__ import annotations

import re

import numpy as np

from doffsim.demo.behaviour import draw_behaviour
from doffsim.demo.behaviour_rates import BehaviourRates, load_behaviour_rates
from doffsim.demo.types import MotionStyle, Subject, check_seed
from doffsim.errors import InvalidValueError
from doffsim.human.anthropometry import Anthropometry, parse_subject

#: Sexes of the population, alternating in this order.
POPULATION_SEXES = ("female", "male")
#: Range of the stature percentiles drawn (uniformly).
PERCENTILE_RANGE = (5.0, 95.0)
#: Ranges of the motion style fields drawn (uniformly): speed [x nominal],
#: pause [s], noise [m], tremor [rad]. doffsim choices, not measured values.
STYLE_RANGES = {
    "speed": (0.8, 1.2),
    "pause": (0.1, 0.4),
    "noise": (0.002, 0.008),
    "tremor": (0.002, 0.008),
}
#: Largest population (a guard against typos; the draws of s<k> cost O(k)).
MAX_SUBJECTS = 10_000
_SIMULATED_NAME = re.compile(r"s(\d+)")


def make_subject(
    name: str, anthropometry: Anthropometry, seed: int = 0, style: MotionStyle | None = None
) -> Subject:
    """A subject with a given body and seed.

    Args:
        name: Identifier (non-empty).
        anthropometry: Body measurements.
        seed: The seed of everything random about the subject (integer >= 0).
        style: Motion style; default the nominal ``MotionStyle()``.

    Raises:
        InvalidValueError: For an empty name, a bad seed or arguments of the wrong type.
    """
    return Subject(
        name=name,
        anthropometry=anthropometry,
        style=MotionStyle() if style is None else style,
        seed=check_seed(seed),
    )


def simulated_subjects(n: int, seed: int = 0, *,
                       rates: BehaviourRates | None = None) -> tuple[Subject, ...]:
    """A population of n simulated subjects (drawing rules in the module docstring).

    Deterministic: the same (n, seed) gives the same subjects, and the first
    k subjects of a population of n are those of a population of k.

    Args:
        n: Number of subjects, an integer in [1, MAX_SUBJECTS].
        seed: Population seed, integer >= 0.
        rates: The behaviour rates (default ``models/human/behaviour.csv``).

    Raises:
        InvalidValueError: For n or seed out of range or not integers, or a
            bad rates file.
    """
    if (
        isinstance(n, (bool, np.bool_))
        or not isinstance(n, (int, np.integer))
        or not 1 <= n <= MAX_SUBJECTS
    ):
        raise InvalidValueError(
            f"n (number of subjects) must be an integer in [1, {MAX_SUBJECTS}]; got {n!r}"
        )
    seed = check_seed(seed)
    draws = _draws(seed, int(n))
    rates = load_behaviour_rates() if rates is None else rates
    return tuple(_simulated_subject(k, seed, draws[k], rates) for k in range(int(n)))


def _draws(seed: int, n: int) -> np.ndarray:
    """Uniform [0, 1) draws, (n, 5): percentile, speed, pause, noise, tremor per subject.

    Row k is the (5k)-th to (5k+4)-th double of ``default_rng(seed)``
    whatever n is (numpy fills the array in order), hence the prefix property.
    """
    return np.random.default_rng(seed).random((n, 1 + len(STYLE_RANGES)))


def _simulated_subject(k: int, seed: int, u: np.ndarray, rates: BehaviourRates) -> Subject:
    """Subject k (0-based) of the population ``seed``, from its five uniform draws."""
    lo, hi = PERCENTILE_RANGE
    percentile = lo + (hi - lo) * float(u[0])
    ranges = STYLE_RANGES.items()
    style = MotionStyle(
        **{f: a + (b - a) * float(x) for (f, (a, b)), x in zip(ranges, u[1:], strict=True)}
    )
    # The k-th child of SeedSequence(seed).spawn(n), for any n > k.
    child = np.random.SeedSequence(seed, spawn_key=(k,))
    subject_seed = int(child.generate_state(1, dtype=np.uint32)[0])
    return Subject(
        name=f"s{k + 1:02d}",
        anthropometry=Anthropometry.from_percentile(
            percentile, POPULATION_SEXES[k % len(POPULATION_SEXES)]
        ),
        style=style,
        seed=subject_seed,
        behaviour=draw_behaviour(subject_seed, rates),
    )


def subject_from_name(text: str, seed: int = 0) -> Subject:
    """A subject from its name.

    * ``"p<percentile>-<sex>"`` (``"p50-female"``, ``"p95-male"``): the
      stature-percentile body, nominal style, subject seed ``seed``.
    * ``"s<k>"`` (``"s03"``, ``"s3"``): subject k of
      ``simulated_subjects(k, seed)``, ``seed`` being the population seed.

    Args:
        text: The name (case and surrounding spaces ignored).
        seed: Subject seed (``p..`` names) or population seed (``s..`` names), >= 0.

    Raises:
        InvalidValueError: For a name of neither form, a percentile outside
            [1, 99], an unknown sex or a bad seed.
    """
    if not isinstance(text, str):
        raise InvalidValueError(f"subject name must be a string; got {text!r}")
    name = text.strip().lower()
    match = _SIMULATED_NAME.fullmatch(name)
    if match:
        k = int(match.group(1))
        if not 1 <= k <= MAX_SUBJECTS:
            raise InvalidValueError(
                f"subject {text!r}: simulated subjects are s01 to s{MAX_SUBJECTS}"
            )
        seed = check_seed(seed)
        return _simulated_subject(k - 1, seed, _draws(seed, k)[-1], load_behaviour_rates())
    if name.startswith("p") and "-" in name:
        return make_subject(name, parse_subject(name), seed)
    raise InvalidValueError(
        f"subject {text!r} is not valid. Use p<percentile>-<sex> (e.g. p50-female, p95-male) "
        "or s<number> for a simulated subject (e.g. s03)"
    )
