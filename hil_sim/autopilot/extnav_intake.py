"""What the emulated vehicle takes in for ExternalNav: a companion's
VISION_POSITION_ESTIMATE handed to its ExternalNav (external_nav.py), whose EKF3
texts go out as STATUSTEXT, and the EKF origin a companion sets with
SET_GPS_GLOBAL_ORIGIN, which a boat without GPS needs for locations (LOITER, RTL,
position targets). Pure: the vehicle's state in, its state changed.
"""
from __future__ import annotations

from typing import TYPE_CHECKING

from .status_text import SEV_INFO

if TYPE_CHECKING:
    from .vehicle import Vehicle


def handle_vision_position_estimate(v: Vehicle, usec: int, x: float, y: float, covariance,
                                    now_s: float) -> None:
    v.external_nav.handle_vision_position_estimate(usec, x, y, covariance, now_s, v.params)
    flush_extnav_texts(v)


def flush_extnav_texts(v: Vehicle) -> None:
    for text in v.external_nav.texts:
        v.send_text(SEV_INFO, text)
    v.external_nav.texts.clear()


def set_origin(v: Vehicle) -> bool:
    """SET_GPS_GLOBAL_ORIGIN (GCS_MAVLINK::set_ekf_origin): only while none is set."""
    if v.origin_set:
        return False
    v.origin_set = True
    v.home_set = True
    return True
