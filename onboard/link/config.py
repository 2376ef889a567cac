"""The `autopilot:` section: how the boat reaches its autopilot and how it asks
for control. Read by onboard/config_reader.py; used by the link and the client."""
from __future__ import annotations

from dataclasses import dataclass

from onboard.config_reader import FieldError, setting
from onboard.link.endpoint import Endpoint, parse_endpoint

# Default autopilot port of boat i: 14550 + 10*(i-1) (DESIGN.md "Default ports").
AUTOPILOT_PORT_BASE = 14550
AUTOPILOT_PORT_STRIDE = 10


def default_autopilot_port(boat_id: int) -> int:
    return AUTOPILOT_PORT_BASE + AUTOPILOT_PORT_STRIDE * (boat_id - 1)


def default_autopilot_url(boat_id: int) -> str:
    return f"udpout:127.0.0.1:{default_autopilot_port(boat_id)}"


@dataclass(frozen=True, slots=True)
class AutopilotConfig:
    # a connection string (onboard/link/endpoint.py); default udpout to the boat's port
    url: str = setting()
    system_id: int = setting(ge=1, le=255)     # the autopilot's MAVLink system id (= boat id)
    component_id: int = setting(1, ge=0, le=255)   # 1 = MAV_COMP_ID_AUTOPILOT1
    heartbeat_timeout_s: float = setting(3.0, gt=0)   # wall seconds without HEARTBEAT -> link lost
    stream_rate_hz: float = setting(20.0, gt=0, le=200)   # the telemetry the mission's tick reads
    monitor_rate_hz: float = setting(2.0, gt=0, le=200)   # the other streams (logged, not steered on)
    manage_mode: bool = setting(True)          # set MANUAL/GUIDED ourselves
    auto_arm: bool = setting(True)             # arm ourselves once in the wanted mode
    retry_initial_s: float = setting(1.0, gt=0)    # first retry delay for mode/arm/stream requests
    retry_max_s: float = setting(8.0, gt=0)        # backoff cap
    # TIMESYNC requests, to measure the link's round trip (boat-clock seconds; 0: none)
    timesync_period_s: float = setting(1.0, ge=0)
    # how long the autopilot waits for the boat before its failsafe acts:
    # FS_GCS_TIMEOUT + FS_TIMEOUT (the field file's 5 + 1.5). A round trip over it
    # explains a failsafe on a link that never fell silent
    link_failsafe_s: float = setting(6.5, gt=0)
    # after such a failsafe, claim the mode again once the round trip is under this
    # (RC_OVERRIDE_TIME: below it a delay never reaches the pods)
    reclaim_round_trip_s: float = setting(1.0, gt=0)
    signing_key: str | None = setting(None)    # MAVLink 2 signing key file (onboard/link/signing.py)
    # send the mission's own pose to the autopilot (VISION_POSITION_ESTIMATE) for
    # EKF3's ExternalNav source (docs/field-link.md)
    external_nav: bool = setting(False)
    # with external_nav: where the local NED origin is, sent as the autopilot's EKF
    # origin (SET_GPS_GLOBAL_ORIGIN) so that its position is also a location
    ekf_origin_deg: tuple[float, float] | None = setting(None, what="lat_deg, lon_deg")

    def __post_init__(self):
        try:
            parse_endpoint(self.url)
        except ValueError as exc:
            raise FieldError("url", f"{exc} (got {self.url!r})") from None
        if self.signing_key is not None:
            from onboard.link.signing import SigningKeyError, read_key_file
            try:
                read_key_file(self.signing_key)
            except SigningKeyError as exc:
                raise FieldError("signing_key", str(exc)) from None
        if self.ekf_origin_deg is not None:
            lat, lon = self.ekf_origin_deg
            if not (-90 <= lat <= 90 and -180 <= lon <= 180):
                raise FieldError("ekf_origin_deg", f"expected [lat_deg, lon_deg] within +-90, +-180, "
                                 f"got [{lat:g}, {lon:g}]")
            if not self.external_nav:
                raise FieldError("ekf_origin_deg", "is sent only with external_nav: true")
        if self.reclaim_round_trip_s >= self.link_failsafe_s:
            raise FieldError("reclaim_round_trip_s", f"expected a number < link_failsafe_s "
                             f"({self.link_failsafe_s:g}), got {self.reclaim_round_trip_s:g}")
        if self.retry_max_s < self.retry_initial_s:
            raise FieldError("retry_max_s", f"expected a number >= {self.retry_initial_s:g}, "
                             f"got {self.retry_max_s:g}")

    @property
    def endpoint(self) -> Endpoint:
        return parse_endpoint(self.url)
