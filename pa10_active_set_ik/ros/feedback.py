# Copyright 2026 The pa10_active_set_ik authors
# SPDX-License-Identifier: Apache-2.0
"""
The arm's measured joint state, without ROS: checked, put in chain order, and its band.

With ``feedback`` on, ik_node commands a real arm and reads back where it is: the tracker
(:mod:`.tracker`) starts from the first complete measured state, keeps its commands within a
band around the newest one, and starts again from it when the arm has left its commands
(doc/design.md, "The arm in the loop").
"""

from collections import Counter
from dataclasses import dataclass
from enum import IntEnum, StrEnum
import math
from operator import gt, itemgetter, le, lt, sub
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from ..exceptions import RequestError
from ..ik.model import ArmModel
from ..ik.motion_limits import Leash
from ..ik.numerics import clip
from ..ik.target import MAX_COORDINATE

Array = NDArray[np.float64]
Floats = tuple[float, ...]
# A state's chain joints: positions, velocities (None: none given), beyond a limit.
Picked = tuple[Floats, Floats | None, bool]
# Of resync_tolerance: how far a command may run ahead of the measured state it follows.
LEASH_FRACTION = 0.5


class CommandInterface(StrEnum):
    """The form of the commands on joint_command (the ``command_interface`` parameter)."""

    JOINT_STATE = 'joint_state'     # sensor_msgs/JointState, positions and velocities
    POSITION = 'position'           # std_msgs/Float64MultiArray, joint_names order
    VELOCITY = 'velocity'           # std_msgs/Float64MultiArray, joint_names order
    TRAJECTORY = 'trajectory'       # trajectory_msgs/JointTrajectory, one point


class Feedback(IntEnum):
    """What the measured joint state allows (values match IKStatus.FEEDBACK_*)."""

    OFF = 0          # feedback false: the node drives the arm it integrates
    WAITING = 1      # no measured state with every joint of the chain yet: nothing commanded
    TRACKING = 2     # commands follow the goal within the band around the measured state
    STALE = 3        # braking to rest, holding: no measured state for state_timeout, one
    #                  farther beyond a limit than commanded, or the commands beyond
    #                  resync_tolerance of the newest until a newer one


class _Hold(IntEnum):
    """Why the node holds (Feedback.STALE): each reason is said when it begins."""

    NONE = 0
    SILENCE = 1         # no good measured state for state_timeout
    OFF_LIMITS = 2      # a state farther beyond a limit than commanded
    LEFT = 3            # commands beyond resync_tolerance of a state no newer one has followed


@dataclass(frozen=True)
class FeedbackConfig:
    """The feedback parameters: the commands' form and the measured state's tolerances."""

    command_interface: CommandInterface
    resync_tolerance: float       # rad: a command and the measured state further apart resync
    state_timeout: float          # s on the node's clock: a measured state older is stale


class Measured(NamedTuple):
    """One measured joint state, in the chain's order."""

    positions: Floats      # rad
    velocities: Floats | None      # rad/s, as sent; None: the message gave none
    outside: bool          # beyond a position limit (enforced ones only)
    stamp: float           # s: its header stamp
    received: float        # s: the node's clock when it arrived

    @property
    def q(self) -> Array:
        """Return the positions as an array (rad)."""
        return np.array(self.positions, dtype=float)


class ChainOrder:
    """
    The chain's joints in a JointState's arrays: in any order, among other joints (a gripper's).

    Where they are is found once for the names a robot sends and kept while it sends the same.
    """

    def __init__(self, chain: tuple[str, ...]):
        self.chain = chain
        self._names: tuple[str, ...] | None = None
        self._pick = _picker([])
        self.set_limits(None)

    def set_limits(self, limits: tuple[Array, Array] | None) -> None:
        """Say from now on whether states are beyond (lower, upper) position limits; None: none."""
        n = len(self.chain)
        checked = None if limits is None else (tuple(limits[0].tolist()),
                                               tuple(limits[1].tolist()))
        lower, upper = checked or ((-math.inf,) * n, (math.inf,) * n)
        # Positions within the first two are finite, within MAX_COORDINATE and inside the
        # limits: one pass of comparisons checks a state that is fine (NaN fails every
        # comparison). One attribute, so that the loop never reads half of a change.
        self._bounds = (tuple(max(low, -MAX_COORDINATE) for low in lower),
                        tuple(min(high, MAX_COORDINATE) for high in upper), checked)

    def state(self, names, positions, velocities) -> Picked | None:
        """
        Return the chain joints' positions, velocities and whether a position is beyond a limit.

        Plain floats, in the chain's order; the velocities as sent, None if the message gives
        none (the lengths differ). None instead: the message names none of the chain joints
        (another driver's joints only, a gripper's beside the arm's on joint_states).

        RequestError for names and positions of different lengths, a joint named twice, or a
        chain joint missing or with a position not finite or beyond MAX_COORDINATE.
        """
        if len(names) != len(positions):
            raise RequestError(f'{len(names)} names but {len(positions)} positions')
        if names is not self._names:
            names = tuple(names)
            if names != self._names:
                index = self._find(names)
                self._pick = None if index is None else _picker(index)
            self._names = names
        if self._pick is None:
            return None
        q = self._pick(positions)
        low, high, limits = self._bounds
        try:
            inside = all(map(le, low, q)) and all(map(le, q, high))
        except (TypeError, ArithmeticError):    # not numbers (a Decimal NaN): the Python API's
            raise RequestError(f'positions not numbers: {list(q)[:10]}') from None
        outside = not inside and self._outside(q, limits)
        # Floats from here on, whatever numbers the Python API gave (a Decimal's arithmetic
        # with floats fails); within MAX_COORDINATE once checked, so none overflows.
        q = tuple(map(float, q))
        return q, self._pick(velocities) if len(velocities) == len(names) else None, outside

    def _outside(self, q: Floats, limits: tuple[Floats, Floats] | None) -> bool:
        """Say whether ``q`` is beyond ``limits``; RequestError if it is not finite or absurd."""
        if not all(map(_finite, q)):
            bad = [name for name, value in zip(self.chain, q) if not _finite(value)]
            raise RequestError(f'positions not finite: {bad}')
        if max(map(abs, q)) > MAX_COORDINATE:       # no arm's, nor the solver's
            bad = [name for name, value in zip(self.chain, q) if abs(value) > MAX_COORDINATE]
            raise RequestError(f'positions beyond +-{MAX_COORDINATE:g} rad: {bad}')
        return limits is not None and (any(map(lt, q, limits[0])) or any(map(gt, q, limits[1])))

    def _find(self, names: tuple[str, ...]) -> list[int] | None:
        where = {name: k for k, name in enumerate(names)}
        if len(where) != len(names):
            twice = sorted(name for name, count in Counter(names).items() if count > 1)
            raise RequestError(f'{len(twice)} joints named more than once: {twice[:10]}')
        missing = [name for name in self.chain if name not in where]
        if len(missing) == len(self.chain):
            return None
        if missing:
            raise RequestError(f'chain joints missing: {missing}')
        return [where[name] for name in self.chain]


def _picker(index: list[int]):
    """Return a function giving the items at ``index`` of a sequence, as a tuple."""
    if len(index) < 2:          # itemgetter of one index gives the item, not a tuple
        return lambda values: tuple(values[k] for k in index)
    return itemgetter(*index)


class FeedbackStep(NamedTuple):
    """What the measured state makes of one control period (:meth:`ArmFeedback.step`)."""

    status: Feedback
    q: Array | None = None            # the state to step from: the command's or the measured
    velocity: Array | None = None
    leash: Leash | None = None        # the band around the measured state
    resynced: bool = False            # q, velocity: the measured state
    message: str = ''                 # '' when there is nothing new to say
    age: float = math.nan             # s since the newest measured state arrived
    stamp: float = math.nan           # s: its header stamp
    gap: float = math.nan             # rad: the largest |command - measured| before the step
    distrusted: Floats | None = None  # the newest positions, held as off the commands

    @property
    def measured(self) -> Floats | None:
        """Return the newest measured positions while tracking (the band's centre), else None."""
        return None if self.leash is None else self.leash.centre


class ArmFeedback:
    """
    The newest measured joint state and what it makes of each period.

    One thread measures and steps (the control loop); any may read :attr:`newest`.
    """

    def __init__(self, config: FeedbackConfig, joint_names: tuple[str, ...]):
        self._names = joint_names
        self.config = config        # replaced whole when the parameters change
        self._order = ChainOrder(joint_names)
        self._newest: Measured | None = None
        self._refused_since: float | None = None     # s: the first of older stamps in a row
        self._started = False
        self._held = _Hold.NONE
        self.hold_reason = ''       # why the node holds (said when the hold began), or ''
        self._resync_at = config.resync_tolerance     # rad: the tolerance deciding a resync
        self._said_outside = False      # the last state reported was beyond a limit
        self._seen: Measured | None = None     # the newest state at the last period
        self._unchanged = 0       # periods run since a new measured state arrived
        self.rejected = 0         # measured messages refused (bad or out of order)
        self._refusal = ''        # why the last one since the newest good state was refused
        self.resyncs = 0          # starts again from the measured state, after the first
        self.resync_joints: tuple[str, ...] = ()     # those of the last one

    def set_limits(self, limits: tuple[Array, Array] | None) -> None:
        """Check states against (lower, upper) position limits from now on; None: none."""
        self._order.set_limits(limits)

    @property
    def newest(self) -> Measured | None:
        """Return the newest measured state, None before the first."""
        return self._newest

    @property
    def started(self) -> bool:
        """Return whether a period has started from a measured state."""
        return self._started

    def measure(self, names, positions, velocities, stamp: float, received: float) -> bool:
        """
        Take a measured state; False for one of none of the chain's joints (not counted).

        RequestError, counted, for one that is bad or out of order, or of none of the chain's
        joints before the first good one (a robot whose joints are named otherwise).

        Out of order: stamped before the newest. Once such states have been refused for
        state_timeout, or the node's clock has gone back, the stamps start again: a robot's
        clock that stepped (one stamp in the future) or restarted, a simulator reset.
        """
        try:
            picked = self._order.state(names, positions, velocities)
            if picked is None:
                if self._newest is None:      # the arm's joints named otherwise: say so
                    raise RequestError(f'none of the chain joints {list(self._names)} named: '
                                       f'{list(names)[:10]}')
                return False
            newest = self._newest
            if newest is not None and stamp < newest.stamp and received >= newest.received:
                if self._refused_since is None:
                    self._refused_since = received
                if received - self._refused_since <= self.config.state_timeout:
                    raise RequestError(f'stamp {stamp:.9f} s is older than the last '
                                       f"measured state's, {newest.stamp:.9f} s")
            self._refused_since = None
            self._newest = Measured(*picked, stamp, received)
            self._refusal = ''
        except RequestError as error:
            self.rejected += 1
            self._refusal = str(error)
            raise
        return True

    def step(self, now: float, period: float, q: Array, velocity: Array,
             model: ArmModel, limits_enforced: bool = True) -> FeedbackStep:
        """
        Say where this period steps from: the command's state, or the measured one.

        ``now`` is the node's clock (s), ``period`` the control period; ``q`` and ``velocity``
        the state of the last command; ``model`` has the limits, which a measured state may be
        beyond (``limits_enforced``: the configuration's enforce_limits). A state is stale once
        it is older than state_timeout and as many periods have run without a newer one: a
        node that stalled has not seen the newest yet.
        """
        newest = self._newest
        if newest is None:
            return FeedbackStep(Feedback.WAITING, message=(
                'waiting for a measured joint state with every joint of the chain on '
                'joint_states; nothing is commanded until then'))
        self._unchanged = self._unchanged + 1 if newest is self._seen else 0
        self._seen = newest
        age = now - newest.received
        if age < 0.0:       # the node's clock went back (a simulator's reset): age it from now
            self._newest = newest = self._seen = newest._replace(received=now)
            self._refused_since = -math.inf     # and take the stamps that start again
            age = 0.0
        config = self.config        # one configuration for the whole period
        timeout, tolerance = config.state_timeout, config.resync_tolerance
        # Once silent, only a newer state ends the hold (not a longer state_timeout).
        silent = self._held is _Hold.SILENCE and self._unchanged > 0
        if silent or (age > timeout and self._unchanged * period > timeout):
            message = ''
            if self._held is not _Hold.SILENCE:
                refused = f'; the last one refused: {self._refusal}' if self._refusal else ''
                message = self._hold(_Hold.SILENCE, (
                    f'no good measured joint state for {age:.3g} s (state_timeout '
                    f'{timeout:g} s){refused}: braking to rest and holding'))
            return FeedbackStep(Feedback.STALE, q, velocity, age=age, stamp=newest.stamp,
                                message=message)
        positions = newest.positions
        gap = max(map(abs, map(sub, q.tolist(), positions)))
        # The band the commands keep to around the state, on either side.
        band = Leash(positions, LEASH_FRACTION * tolerance)
        # A tolerance narrowed at run time decides resyncs once the gap is within it: until
        # then the narrower band pulls the commands in, and the wider one still decides.
        if gap <= tolerance or tolerance > self._resync_at:
            self._resync_at = tolerance
        if self._started and gap <= self._resync_at:
            # Back from a silence within the tolerance: the arm kept to the commands, which
            # go on from where they are; a start from the state would jump back to it.
            message = ('measured joint state back within resync_tolerance: following on from '
                       'the commands') if self._held else ''
            self._hold(_Hold.NONE)
            if newest.outside is not self._said_outside:
                message = '; '.join(filter(None, (message, self._outside_news(newest, model))))
            return FeedbackStep(Feedback.TRACKING, q, velocity, band, False, message, age,
                                newest.stamp, gap)
        measured = newest.q
        off = np.abs(q - measured) > self._resync_at
        if self._started and limits_enforced:
            # Of the joints that left the commands: a hair past a limit elsewhere is no offset.
            farther = off & (beyond_limits(measured, model) > beyond_limits(q, model))
            if farther.any():
                return self._hold_off_limits(farther, q, velocity, age, newest, gap)
        if self._started and self._unchanged > 0:
            # A state is judged once, in the period it arrives: since then the commands have
            # moved on, and the arm with them (a robot that sends its state at a fraction of
            # the control rate, or that fell silent). Starting from it again would command the
            # arm back to where it was, at the velocity it had then. The commands have left its
            # band, which no newer state confirms the arm has followed: they brake to rest and
            # hold until one comes (a hold it began goes on).
            if self._held is _Hold.OFF_LIMITS:
                return FeedbackStep(Feedback.STALE, q, velocity, age=age, stamp=newest.stamp,
                                    gap=gap, distrusted=newest.positions)
            message = ''
            if self._held is not _Hold.LEFT:
                message = self._hold(_Hold.LEFT, (
                    f'commands {gap:.3g} rad from the newest measured joint state, beyond '
                    'resync_tolerance, with no newer state: braking to rest and holding until '
                    'one comes'))
            return FeedbackStep(Feedback.STALE, q, velocity, age=age, stamp=newest.stamp,
                                gap=gap, message=message)
        message = self._restart_message(off)
        # From the arm's motion, so that its commands do not stop it short where it still
        # moves (pushed by hand, after the node stalled, or at start-up).
        limits = model.velocity_limits
        moving = clip(_velocity(newest.velocities, len(positions)), -limits, limits)
        self._started = True
        self._hold(_Hold.NONE)
        outside = self._outside_news(newest, model)
        return FeedbackStep(Feedback.TRACKING, measured, moving, band, True,
                            message + (f'; {outside}' if outside else ''), age, newest.stamp,
                            gap)

    def _outside_news(self, newest: Measured, model: ArmModel) -> str:
        """Say which joints ``newest`` has beyond a limit, or that it is back inside them."""
        was, self._said_outside = self._said_outside, newest.outside
        if newest.outside:
            return outside_message(self._names, newest.positions, model.lower, model.upper)
        return 'measured joint state back inside the position limits' if was else ''

    def _hold_off_limits(self, farther: NDArray[np.bool_], q: Array, velocity: Array,
                         age: float, newest: Measured, gap: float) -> FeedbackStep:
        """
        Brake to rest and hold: the arm is measured farther beyond a limit than commanded.

        A resync would command it there, where no command had taken it; an arm whose state
        reads off its commands (an offset) would then be read farther on at every resync, and
        commanded past its limits without end. So the node holds until the state is back
        within resync_tolerance of the commands, or inside the limits (then a resync). The arm
        may be where it reads, though: velocity commands brake within the limits from there too.
        """
        message = ''
        if self._held is not _Hold.OFF_LIMITS:
            joints = ', '.join(n for n, f in zip(self._names, farther.tolist()) if f)
            message = self._hold(_Hold.OFF_LIMITS, (
                'measured joint state off the commands by more than resync_tolerance, '
                f'{joints} farther beyond a limit than commanded (an offset between the '
                "arm's commands and its state?): braking to rest and holding"))
        return FeedbackStep(Feedback.STALE, q, velocity, age=age, stamp=newest.stamp, gap=gap,
                            message=message, distrusted=newest.positions)

    def _hold(self, kind: _Hold, reason: str = '') -> str:
        """Hold for ``kind``'s ``reason`` (or hold no more); return the reason."""
        self._held, self.hold_reason = kind, reason
        return reason

    def _restart_message(self, beyond: NDArray[np.bool_]) -> str:
        """Count a start from the measured state (``beyond``: the joints off the command)."""
        if not self._started:
            return 'started from the measured joint state'
        self.resyncs += 1
        self.resync_joints = tuple(n for n, b in zip(self._names, beyond.tolist()) if b)
        return (f'resynchronised: {", ".join(self.resync_joints)} left the command by more '
                f'than resync_tolerance ({self.config.resync_tolerance:g} rad; the arm was '
                'stopped, blocked or moved): started again from the measured state')


def beyond_limits(q: Array, model: ArmModel) -> Array:
    """Return how far each joint of ``q`` is beyond its position limits (rad, 0 inside)."""
    return np.maximum(np.maximum(model.lower - q, q - model.upper), 0.0)


def _finite(value) -> bool:
    """Say whether a number is finite, comparing: an int too large for a float is too."""
    return value == value and abs(value) != math.inf


def _velocity(velocities: Floats | None, n: int) -> Array:
    """Return measured velocities as an array: 0 unless every one is a finite number."""
    try:
        given = velocities is not None and all(map(_finite, velocities))
        return np.array(velocities, dtype=float) if given else np.zeros(n)
    except (TypeError, ValueError, ArithmeticError):   # not numbers (the Python API)
        return np.zeros(n)


def outside_message(names, q, lower: Array, upper: Array) -> str:
    """Say which joints of a measured state (``q``, floats) are beyond their limits; '' if none."""
    beyond = [f'{name} {value - high:.4g} rad beyond its upper limit' if value > high
              else f'{name} {low - value:.4g} rad beyond its lower limit'
              for name, value, low, high in zip(names, q, lower.tolist(),
                                                upper.tolist()) if not low <= value <= high]
    if not beyond:
        return ''
    return f'measured {", ".join(beyond)}: moving it only back inside'
