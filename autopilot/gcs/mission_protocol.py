"""The mission protocol of one ground-station link: upload, download, clear and set current.

Upload: MISSION_COUNT -> MISSION_REQUEST_INT for each item -> MISSION_ACK. As PX4's mission
manager does: the request is sent again every ``RETRY_S`` (0.25 s) without the expected item,
and the upload is given up after ``TIMEOUT_S`` (5 s) without progress (MISSION_ACK
OPERATION_CANCELLED); an item out of sequence is ignored (the retry asks for the expected one
again), the last item sent again after the upload is acknowledged again. The new items replace
the vehicle's mission only when the last one has arrived and every one was accepted: an upload
that is refused, cancelled or abandoned leaves the active mission as it was.

Answers (MISSION_ACK types): a count above ``MAX_ITEMS`` is NO_SPACE; an item the vehicle
cannot fly gets ``MissionItem.check``'s code (INVALID_PARAM5_X for a NaN latitude, ...) and
ends the upload; an item of another mission type or outside any upload is ERROR; a second
ground station starting an upload while one is under way is DENIED (the first goes on).
A count of 0 clears the mission.

Download: MISSION_REQUEST_LIST -> MISSION_COUNT, then each MISSION_REQUEST_INT (or
MISSION_REQUEST) answered with MISSION_ITEM_INT (or MISSION_ITEM). Two mission types are
kept, each in its own store: the mission (MAV_MISSION_TYPE_MISSION, the commander's
``MissionStore``; the current item is moved through the commander) and the geofence
(MAV_MISSION_TYPE_FENCE: polygon and circle zones, checked by
``autopilot.commander.geofence.item_check`` and, once all have arrived, ``fence_check``).
Rally lists are empty and their uploads refused (MAV_MISSION_UNSUPPORTED). MISSION_CLEAR_ALL
of type ALL clears both.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

from pymavlink.dialects.v20 import common as mavlink

from autopilot.commander.geofence import fence_check, item_check
from autopilot.commander.mission import MissionItem, MissionStore

RETRY_S = 0.25      # PX4: MAVLINK_MISSION_RETRY_TIMEOUT_DEFAULT
TIMEOUT_S = 5.0     # PX4: MAVLINK_MISSION_PROTOCOL_TIMEOUT_DEFAULT
MAX_ITEMS = 1000
M = mavlink


@dataclass
class Upload:
    """An upload under way: who sends it, how many items, those taken so far, the timers (s)."""

    sender: tuple[int, int]
    count: int
    progress_s: float
    requested_s: float
    mission_type: int = M.MAV_MISSION_TYPE_MISSION
    items: list[MissionItem] = field(default_factory=list)


class MissionTransfer:
    """One link's side of the mission protocol; ``handle`` and ``poll`` return what to send back.

    ``set_current(seq) -> bool`` moves the current item (default: the store's own, without
    telling anyone); it is what MISSION_SET_CURRENT calls. ``fence``: the geofence's store
    (None: fence uploads are refused).
    """

    def __init__(self, store: MissionStore,
                 set_current: Callable[[int], bool] | None = None,
                 fence: MissionStore | None = None) -> None:
        self.store = store
        self.stores = {M.MAV_MISSION_TYPE_MISSION: store}
        if fence is not None:
            self.stores[M.MAV_MISSION_TYPE_FENCE] = fence
        self.set_current = set_current or store.set_current
        self.upload: Upload | None = None
        self.finished: tuple[tuple[int, int], int] | None = None  # (sender, last seq) acknowledged

    def handle(self, msg, now_s: float) -> list:
        """Messages answering ``msg`` (a MISSION_* message addressed to this vehicle)."""
        kind = msg.get_type()
        sender = (msg.get_srcSystem(), msg.get_srcComponent())
        mission_type = getattr(msg, "mission_type", M.MAV_MISSION_TYPE_MISSION)
        if kind == "MISSION_COUNT":
            return self._start(msg.count, mission_type, sender, now_s)
        if kind in ("MISSION_ITEM_INT", "MISSION_ITEM"):
            return self._take_item(msg, sender, mission_type, now_s)
        if kind == "MISSION_ACK":
            if self.upload is not None and sender == self.upload.sender:
                self.upload = None  # the ground station gave up its upload
            return []
        if kind == "MISSION_REQUEST_LIST":
            store = self.stores.get(mission_type)
            count = len(store) if store is not None else 0
            return [M.MAVLink_mission_count_message(*sender, count, mission_type)]
        if kind in ("MISSION_REQUEST_INT", "MISSION_REQUEST"):
            store = self.stores.get(mission_type)
            if store is None or not 0 <= msg.seq < len(store):
                return [_ack(sender, M.MAV_MISSION_INVALID_SEQUENCE, mission_type)]
            item = store.items[msg.seq]
            as_int = kind == "MISSION_REQUEST_INT"
            current = mission_type == M.MAV_MISSION_TYPE_MISSION and msg.seq == store.current
            return [item.message(*sender, as_int, current, mission_type)]
        if kind == "MISSION_CLEAR_ALL":
            for kept, store in self.stores.items():
                if mission_type in (kept, M.MAV_MISSION_TYPE_ALL):
                    store.replace(())
            return [_ack(sender, M.MAV_MISSION_ACCEPTED, mission_type)]
        if kind == "MISSION_SET_CURRENT":
            self.set_current(msg.seq)  # an unknown item changes nothing; the answer is the same
            return [M.MAVLink_mission_current_message(self.store.current, len(self.store))]
        return []

    def poll(self, now_s: float) -> list:
        """The item request again after ``RETRY_S``; the upload cancelled after ``TIMEOUT_S``."""
        up = self.upload
        if up is None:
            return []
        if now_s - up.progress_s >= TIMEOUT_S:
            self.upload = None
            return [_ack(up.sender, M.MAV_MISSION_OPERATION_CANCELLED, up.mission_type)]
        if now_s - up.requested_s >= RETRY_S:
            return [self._request(now_s)]
        return []

    def _start(self, count: int, mission_type: int, sender, now_s: float) -> list:
        store = self.stores.get(mission_type)
        if store is None:
            return [_ack(sender, M.MAV_MISSION_UNSUPPORTED, mission_type)]
        if self.upload is not None and sender != self.upload.sender:
            return [_ack(sender, M.MAV_MISSION_DENIED, mission_type)]  # busy with another
        self.upload = None
        if count > MAX_ITEMS:
            return [_ack(sender, M.MAV_MISSION_NO_SPACE, mission_type)]
        if count == 0:
            store.replace(())
            return [_ack(sender, M.MAV_MISSION_ACCEPTED, mission_type)]
        self.upload = Upload(sender, count, now_s, now_s, mission_type)
        return [self._request(now_s)]

    def _take_item(self, msg, sender, mission_type: int, now_s: float) -> list:
        up = self.upload
        if up is None or sender != up.sender:
            if self.finished == (sender, msg.seq):  # our ACK was lost: the sender tries again
                return [_ack(sender, M.MAV_MISSION_ACCEPTED)]
            return [_ack(sender, M.MAV_MISSION_ERROR)]  # no upload of this sender under way
        if mission_type != up.mission_type:
            return [_ack(sender, M.MAV_MISSION_ERROR, mission_type)]
        if msg.seq != len(up.items):
            return []  # out of sequence: ignored; the retry asks for the expected item
        item = MissionItem.from_message(msg)
        fence = mission_type == M.MAV_MISSION_TYPE_FENCE
        verdict = item_check(item) if fence else item.check()
        if verdict != M.MAV_MISSION_ACCEPTED:
            self.upload = None
            return [_ack(sender, verdict, mission_type)]
        up.items.append(item)
        up.progress_s = now_s
        if len(up.items) < up.count:
            return [self._request(now_s)]
        self.upload = None
        verdict = fence_check(tuple(up.items)) if fence else M.MAV_MISSION_ACCEPTED
        if verdict == M.MAV_MISSION_ACCEPTED:
            self.stores[mission_type].replace(up.items)
            self.finished = (sender, up.count - 1)
        return [_ack(sender, verdict, mission_type)]

    def _request(self, now_s: float):
        """MISSION_REQUEST_INT for the next item of the upload (its timer restarts)."""
        up = self.upload
        up.requested_s = now_s
        return M.MAVLink_mission_request_int_message(*up.sender, len(up.items), up.mission_type)


def _ack(target, result: int, mission_type: int = M.MAV_MISSION_TYPE_MISSION):
    return M.MAVLink_mission_ack_message(*target, result, mission_type)
