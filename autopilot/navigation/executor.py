"""The mission executor: ArduPilot Rover's semantics of the mission items.

NAV items (ids <= MAV_CMD_NAV_LAST) are flown one at a time; the DO and CONDITION items that
follow a NAV item run while it is flown, in order, as AP_Mission does: a DO item right away,
a CONDITION_DELAY holding back the DO items after it.  A NAV item that ends first leaves the
rest of its DO items not run (reported as an event).  So a payload release at a site is
written  WAYPOINT(site), LOITER_TIME(site), DO_SET_SERVO: the servo runs as the loiter at the
site begins.

* NAV_WAYPOINT: fly the leg from the previous NAV position (the present position for the
  first one) to it; param2 = acceptance radius (0: WP_RADIUS); param1 = hold time: stop and
  keep station there that long.  Latitude and longitude 0, 0 mean "here".
* NAV_LOITER_UNLIM / NAV_LOITER_TIME (param1 s, counted from arrival): go there, keep station.
* NAV_RETURN_TO_LAUNCH: fly to the nearest rally point or home; done on arrival.
* NAV_DELAY: keep station where the boat is for param1 seconds (a time of day is skipped).
* DO_CHANGE_SPEED: param2 > 0 is the speed from now on (<= 0: back to the default).
* DO_SET_HOME: param1 = 1 the present position, else the item's position.
* DO_SET_SERVO / DO_SET_RELAY: through the vehicle's aux outputs (the payload release).
* DO_JUMP: to item param1, param2 times (-1: for ever); counted per jump item.
* anything else: skipped with an event ("skipped item N: ..."), the mission goes on.

The executor drives a :class:`MissionContext` (the navigator): it asks it to fly a leg or
keep station and learns from it whether the leg is done.  States: NOT_STARTED, ACTIVE,
PAUSED (started, AUTO left: ``resume`` continues with the current item), COMPLETE.
"""
from __future__ import annotations

import math
from typing import Protocol

from autopilot.navigation.items import (CONDITION_DELAY, DO_CHANGE_SPEED, DO_JUMP, DO_SET_HOME,
                                        DO_SET_RELAY, DO_SET_SERVO, NAV_DELAY, NAV_LOITER_TIME,
                                        NAV_LOITER_UNLIM, NAV_RETURN_TO_LAUNCH, NAV_WAYPOINT,
                                        MissionItem)
from autopilot.navigation.mission import (DO_SUPPORTED, NAV_SUPPORTED, Mission, command_name,
                                          is_nav, param)
from autopilot.status import (MISSION_STATE_ACTIVE, MISSION_STATE_COMPLETE, MISSION_STATE_NO_MISSION,
                              MISSION_STATE_NOT_STARTED, MISSION_STATE_PAUSED)

NOT_STARTED, ACTIVE, PAUSED, COMPLETE = "not started", "active", "paused", "complete"
_STATE_CODES = {NOT_STARTED: MISSION_STATE_NOT_STARTED, ACTIVE: MISSION_STATE_ACTIVE,
                PAUSED: MISSION_STATE_PAUSED, COMPLETE: MISSION_STATE_COMPLETE}
TRAVEL, WAIT = "travel", "wait"
# NAV items that may end in one tick: the next item begins in the tick its predecessor ended (so
# no tick flies without a leg), but one that ends at once (a waypoint under the boat, NAV_DELAY 0,
# a DO_JUMP loop of them) waits for the next tick: the executor never spins (Rover ends one a loop)
NAV_ENDS_PER_TICK = 2


class MissionContext(Protocol):
    """What the executor needs from the vehicle (the navigator implements it)."""

    def now(self) -> float: ...
    def position_ne(self) -> tuple[float, float]: ...
    def item_ne(self, item: MissionItem) -> tuple[float, float]: ...
    def return_point_ne(self) -> tuple[float, float]: ...
    def fly_leg(self, origin: tuple[float, float], dest: tuple[float, float], speed_m_s: float,
                radius_m: float, next_dest: tuple[float, float] | None, key: object,
                join: bool = False) -> bool: ...
    def keep_station(self, point: tuple[float, float], key: object) -> None: ...
    def default_speed(self) -> float: ...
    def wp_radius(self) -> float: ...
    def do_servo(self, servo: int, pulse_us: int) -> tuple[bool, str]: ...
    def do_relay(self, relay: int, on: bool) -> tuple[bool, str]: ...
    def do_set_home(self, lat_deg: float | None, lon_deg: float | None) -> tuple[bool, str]: ...
    def event(self, kind: str, detail: str) -> None: ...


class MissionExecutor:
    def __init__(self) -> None:
        self.mission = Mission()
        self.state = NOT_STARTED
        self.nav_index: int | None = None     # the NAV item being flown
        self.resume_index = 1                  # where start/resume begins (set_current)
        self.reached_seq = -1
        self.speed_m_s: float | None = None    # DO_CHANGE_SPEED (None: the default)
        self._jumps: dict[int, int] = {}
        self._phase = TRAVEL
        self._wait_until = math.inf
        self._origin: tuple[float, float] | None = None
        self._dest: tuple[float, float] | None = None
        self._do_list: list[int] = []          # DO/CONDITION items of this NAV item, in order
        self._delay_until: float | None = None # CONDITION_DELAY in progress
        self._leg_key = 0                      # changes whenever a new leg starts
        self._pending: int | None = None       # index to start at the next update
        self._ended = False                    # the NAV item flown has ended (advance first)

    # ------------------------------------------------------------------ commands
    @property
    def mission_state(self) -> int:
        if len(self.mission) <= 1:
            return MISSION_STATE_NO_MISSION
        return _STATE_CODES[self.state]

    @property
    def current_seq(self) -> int:
        """MISSION_CURRENT.seq: the NAV item flown, or the one a start would begin with."""
        if len(self.mission) <= 1:
            return 0
        if self.nav_index is not None and self.state in (ACTIVE, PAUSED):
            return self.nav_index
        if self.state == COMPLETE:
            return len(self.mission) - 1
        return min(self.resume_index, len(self.mission) - 1)

    def item_problem(self, seq: object, what: str) -> str:
        """Why ``seq`` is not an item of the mission ("" if it is)."""
        n = len(self.mission)
        if n <= 1:
            return "no mission"
        if not (isinstance(seq, int) and 0 <= seq < n):
            return f"{what} {seq!r} outside 0..{n - 1}"
        return ""

    def replace(self, mission: Mission) -> None:
        """Swap in a new mission (atomically).  A mission being flown or paused continues at the
        item it was at or about to fly (a current item set) if the new one has it, else at 1; no
        index of the old mission survives beyond the new one's end."""
        at = self._pending if self._pending is not None else self.nav_index
        self.mission = mission
        self._jumps = {}
        self._do_list = []
        self._ended = False
        if len(mission) <= 1:
            self.state, self.nav_index, self.resume_index, self._pending = NOT_STARTED, None, 1, None
            return
        if self.state in (ACTIVE, PAUSED) and at is not None:
            index = at if at < len(mission) else 1
            self.nav_index = None
            self._pending = index
            self.resume_index = index
        elif self.resume_index >= len(mission):
            self.resume_index = 1

    def start(self, first: int | None = None) -> None:
        """MAV_CMD_MISSION_START: from ``first`` (default the first item), jumps reset."""
        self.state = ACTIVE
        self._jumps = {}
        self._do_list = []
        self.speed_m_s = None
        self.reached_seq = -1
        self.nav_index = None
        self._ended = False
        self._pending = max(1, first if first is not None else 1)

    def resume(self) -> None:
        """AUTO entered: continue with the current item (or start if never started/complete)."""
        if self.state in (NOT_STARTED, COMPLETE):
            self.start(self.resume_index if self.state == NOT_STARTED else None)
            return
        self.state = ACTIVE
        if self.nav_index is not None:
            self._restart_nav()

    def pause(self) -> None:
        if self.state == ACTIVE:
            self.state = PAUSED

    def set_current(self, seq: int) -> None:
        """MISSION_SET_CURRENT: fly item ``seq`` now (AUTO) or from the next start/resume."""
        seq = max(1, seq)
        self.resume_index = seq
        self._do_list = []
        self._ended = False
        if self.state == ACTIVE:
            self.nav_index = None
            self._pending = seq
        elif self.state in (PAUSED, COMPLETE):
            self.state = PAUSED
            self.nav_index = None
            self._pending = seq

    # ------------------------------------------------------------------ per tick
    def update(self, ctx: MissionContext) -> None:
        """Advance the mission one tick; the context has been asked to fly or keep station."""
        if self.state != ACTIVE:
            return
        if self._pending is not None:
            index, self._pending = self._pending, None
            if not self._advance(ctx, index, run_do=True):
                self._complete(ctx)
                return
        for _ in range(NAV_ENDS_PER_TICK):
            if self._ended:                        # the item flown ended: the next one begins
                self._ended = False
                assert self.nav_index is not None
                if not self._advance(ctx, self.nav_index + 1, run_do=False):
                    self._complete(ctx)
                    return
            if not self._fly(ctx):
                break
            self._ended = True
        self._run_do(ctx)

    # ------------------------------------------------------------------ internals
    @property
    def last_point(self) -> tuple[float, float] | None:
        """Where the last NAV item flown went (the mission's end point once complete)."""
        return self._dest

    def _complete(self, ctx: MissionContext) -> None:
        self.state = COMPLETE
        self.nav_index = None
        self._do_list = []
        ctx.event("mission", "Mission Complete")

    def _report_reached(self, ctx: MissionContext) -> None:
        self.reached_seq = self.nav_index
        ctx.event("mission", f"reached item {self.nav_index}")

    def _advance(self, ctx: MissionContext, index: int, run_do: bool) -> bool:
        """Start the next NAV item at or after ``index`` (following DO_JUMPs); False at the end.

        With ``run_do`` (start, set current) the DO items met before it belong to it; in
        normal sequencing they were the previous NAV item's and are passed over."""
        if self._do_list:
            ctx.event("mission", f"items {', '.join(map(str, self._do_list))} not run: "
                                 f"item {self.nav_index} ended first")
        items = self.mission.items
        do_before: list[int] = []
        steps = 0
        while index < len(items):
            steps += 1
            if steps > 100 * len(items) + 1000:     # jumps that never reach a NAV item
                ctx.event("mission", "DO_JUMP loop without a NAV item: mission ended")
                return False
            item = items[index]
            if item.command == DO_JUMP:
                repeat = int(param(item.param2, 0.0))
                done = self._jumps.get(index, 0)
                if repeat < 0 or done < repeat:
                    self._jumps[index] = done + 1
                    index = int(item.param1)
                else:
                    index += 1
                continue
            if not is_nav(item.command):
                if run_do:
                    do_before.append(index)
                index += 1
                continue
            if item.command not in NAV_SUPPORTED or (item.command == NAV_DELAY and param(item.param1, 0.0) < 0):
                why = "time-of-day delay" if item.command == NAV_DELAY else "not supported"
                ctx.event("mission", f"skipped item {index}: {command_name(item.command)} {why}")
                index += 1
                continue
            self._start_nav(ctx, index, do_before)
            return True
        self._do_list = []
        return False

    def _start_nav(self, ctx: MissionContext, index: int, do_before: list[int]) -> None:
        items = self.mission.items
        prev = self._dest if self.nav_index is not None else None
        self.nav_index = index
        self._origin = prev if prev is not None else ctx.position_ne()
        self._restart_nav()
        self._dest = self._target_of(ctx, items[index])
        follow = []
        j = index + 1
        while j < len(items) and not is_nav(items[j].command) and items[j].command != DO_JUMP:
            follow.append(j)
            j += 1
        self._do_list = do_before + follow
        self._delay_until = None

    def _restart_nav(self) -> None:
        """(Re)start the current NAV item on its leg (the origin is kept: a resumed survey
        line is rejoined, not replaced by a new line from wherever the boat is)."""
        self._phase = TRAVEL
        self._wait_until = math.inf
        self._leg_key += 1

    def _target_of(self, ctx: MissionContext, item: MissionItem) -> tuple[float, float] | None:
        c = item.command
        if c == NAV_RETURN_TO_LAUNCH:
            return ctx.return_point_ne()
        if c == NAV_DELAY:
            return ctx.position_ne()
        if item.x == 0 and item.y == 0:              # ArduPilot: 0, 0 = the present position
            return ctx.position_ne()
        return ctx.item_ne(item)

    def _next_leg_dest(self, ctx: MissionContext) -> tuple[float, float] | None:
        """The next NAV waypoint's position if the boat flies on through this one."""
        items = self.mission.items
        here = items[self.nav_index]
        if here.command != NAV_WAYPOINT or param(here.param1, 0.0) > 0.0:
            return None
        j = self.nav_index + 1
        while j < len(items) and not is_nav(items[j].command):
            if items[j].command == DO_JUMP:
                return None                          # where it goes depends on the jump count
            j += 1
        if j >= len(items) or items[j].command != NAV_WAYPOINT or (items[j].x == 0 and items[j].y == 0):
            return None
        return ctx.item_ne(items[j])

    def _fly(self, ctx: MissionContext) -> bool:
        """Fly the current NAV item this tick; True when it is done."""
        item = self.mission.items[self.nav_index]
        c = item.command
        now = ctx.now()
        if c == NAV_DELAY:
            if self._phase == TRAVEL:
                self._phase, self._wait_until = WAIT, now + param(item.param1, 0.0)
            ctx.keep_station(self._dest, ("delay", self._leg_key))
            if now < self._wait_until:
                return False
            self._report_reached(ctx)
            return True
        if self._phase == TRAVEL:
            radius = param(item.param2, 0.0) if c == NAV_WAYPOINT else 0.0
            radius = radius if radius > 0.0 else ctx.wp_radius()
            speed = self.speed_m_s if self.speed_m_s is not None else ctx.default_speed()
            arrived = ctx.fly_leg(self._origin, self._dest, speed, radius, self._next_leg_dest(ctx),
                                  ("leg", self._leg_key), join=c == NAV_RETURN_TO_LAUNCH)
            if not arrived:
                return False
            self._report_reached(ctx)
            hold = param(item.param1, 0.0)
            if c == NAV_WAYPOINT and hold <= 0.0 or c == NAV_RETURN_TO_LAUNCH:
                return True
            self._phase = WAIT
            self._wait_until = now + (math.inf if c == NAV_LOITER_UNLIM else hold)
        ctx.keep_station(self._dest, ("wait", self._leg_key))
        return now >= self._wait_until

    def _run_do(self, ctx: MissionContext) -> None:
        items = self.mission.items
        while self._do_list:
            index = self._do_list[0]
            item = items[index]
            if item.command == CONDITION_DELAY:
                now = ctx.now()
                if self._delay_until is None:
                    self._delay_until = now + param(item.param1, 0.0)
                if now < self._delay_until:
                    return
                self._delay_until = None
            else:
                self._do(ctx, index, item)
            self._do_list.pop(0)

    def _do(self, ctx: MissionContext, index: int, item: MissionItem) -> None:
        c = item.command
        if c not in DO_SUPPORTED:
            ctx.event("mission", f"skipped item {index}: {command_name(c)} not supported")
            return
        if c == DO_CHANGE_SPEED:
            speed = param(item.param2, -1.0)
            self.speed_m_s = speed if speed > 0.0 else None
            ok, why = True, f"speed {speed:g} m/s" if speed > 0.0 else "default speed"
        elif c == DO_SET_HOME:
            ok, why = (ctx.do_set_home(None, None) if item.param1 == 1.0
                       else ctx.do_set_home(item.lat_deg, item.lon_deg))
        elif c == DO_SET_SERVO:
            ok, why = ctx.do_servo(int(item.param1), int(round(item.param2)))
        else:
            ok, why = ctx.do_relay(int(item.param1), param(item.param2, 0.0) != 0.0)
        ctx.event("mission", f"item {index} {command_name(c)}: {why}" if ok
                  else f"item {index} {command_name(c)} failed: {why}")
