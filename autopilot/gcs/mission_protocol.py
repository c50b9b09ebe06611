"""The mission protocol of one ground-station link: upload, download, clear and set current.

Upload: MISSION_COUNT -> MISSION_REQUEST_INT for each item (resent after ``RETRY_S``) ->
MISSION_ACK. Download: MISSION_REQUEST_LIST -> MISSION_COUNT, then each MISSION_REQUEST_INT
(or MISSION_REQUEST) answered with MISSION_ITEM_INT (or MISSION_ITEM). Only the plain mission
type is kept: fence and rally lists are empty, uploads of them are refused. The items go into
the commander's ``MissionStore``; the current item is moved through the commander.
"""

from __future__ import annotations

from collections.abc import Callable

from pymavlink.dialects.v20 import common as mavlink

from autopilot.commander.mission import MissionItem, MissionStore

RETRY_S = 0.5
RETRIES = 6


class MissionTransfer:
    """One link's side of the mission protocol; ``handle`` and ``poll`` return what to send back.

    ``set_current(seq) -> bool`` moves the current item (default: the store's own, without
    telling anyone); it is what MISSION_SET_CURRENT calls.
    """

    def __init__(self, store: MissionStore,
                 set_current: Callable[[int], bool] | None = None) -> None:
        self.store = store
        self.set_current = set_current or store.set_current
        self.upload: dict | None = None

    def handle(self, msg, now_s: float) -> list:
        """Messages answering ``msg`` (a MISSION_* message addressed to this vehicle)."""
        kind = msg.get_type()
        sender = (msg.get_srcSystem(), msg.get_srcComponent())
        mission_type = getattr(msg, "mission_type", 0)
        if kind == "MISSION_COUNT":
            if mission_type != mavlink.MAV_MISSION_TYPE_MISSION:
                return [self._ack(sender, mavlink.MAV_MISSION_UNSUPPORTED, mission_type)]
            if msg.count == 0:
                self.store.replace(())
                return [self._ack(sender, mavlink.MAV_MISSION_ACCEPTED)]
            self.upload = {"sender": sender, "count": msg.count, "items": [], "sent_s": now_s,
                           "retries": 0}
            return [self._request(0)]
        if kind in ("MISSION_ITEM_INT", "MISSION_ITEM"):
            return self._take_item(msg, sender, now_s)
        if kind == "MISSION_REQUEST_LIST":
            count = len(self.store) if mission_type == mavlink.MAV_MISSION_TYPE_MISSION else 0
            return [mavlink.MAVLink_mission_count_message(*sender, count, mission_type)]
        if kind in ("MISSION_REQUEST_INT", "MISSION_REQUEST"):
            known = 0 <= msg.seq < len(self.store)
            if mission_type != mavlink.MAV_MISSION_TYPE_MISSION or not known:
                return [self._ack(sender, mavlink.MAV_MISSION_INVALID_SEQUENCE, mission_type)]
            item = self.store.items[msg.seq]
            as_int = kind == "MISSION_REQUEST_INT"
            return [item.message(*sender, as_int, msg.seq == self.store.current)]
        if kind == "MISSION_CLEAR_ALL":
            if mission_type in (mavlink.MAV_MISSION_TYPE_MISSION, mavlink.MAV_MISSION_TYPE_ALL):
                self.store.replace(())
            return [self._ack(sender, mavlink.MAV_MISSION_ACCEPTED, mission_type)]
        if kind == "MISSION_SET_CURRENT":
            self.set_current(msg.seq)  # an unknown item changes nothing; the answer is the same
            return [mavlink.MAVLink_mission_current_message(self.store.current, len(self.store))]
        return []

    def poll(self, now_s: float) -> list:
        """The item request again when an upload has waited ``RETRY_S``; gives up after retries."""
        up = self.upload
        if up is None or now_s - up["sent_s"] < RETRY_S:
            return []
        if up["retries"] >= RETRIES:
            self.upload = None
            return [self._ack(up["sender"], mavlink.MAV_MISSION_OPERATION_CANCELLED)]
        up["retries"] += 1
        up["sent_s"] = now_s
        return [self._request(len(up["items"]))]

    def _take_item(self, msg, sender, now_s: float) -> list:
        up = self.upload
        if up is None or sender != up["sender"]:
            return []
        expected = len(up["items"])
        if msg.seq != expected:
            return [self._request(expected)]
        item = MissionItem.from_message(msg)
        verdict = item.check()
        if verdict != mavlink.MAV_MISSION_ACCEPTED:
            self.upload = None
            return [self._ack(sender, verdict)]
        up["items"].append(item)
        up["sent_s"], up["retries"] = now_s, 0
        if len(up["items"]) < up["count"]:
            return [self._request(len(up["items"]))]
        self.upload = None
        self.store.replace(up["items"])
        return [self._ack(sender, mavlink.MAV_MISSION_ACCEPTED)]

    def _request(self, seq: int):
        return mavlink.MAVLink_mission_request_int_message(*self.upload["sender"], seq, 0)

    @staticmethod
    def _ack(target, result: int, mission_type: int = 0):
        return mavlink.MAVLink_mission_ack_message(*target, result, mission_type)
