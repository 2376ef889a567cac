"""Own-state estimation: the EKF (filterpy) that fuses IMU, GPS and cube fixes,
and the paper's EWMA baseline. Pure code; see docs/estimation.md."""
from .config import (CubeNoiseConfig, EkfConfig, EstimationConfig, EwmaConfig, GateConfig, GpsNoiseConfig,
                     ImuNoiseConfig, InitConfig, MotionModelConfig, ProcessNoiseConfig)
from .ekf import (ACCEPTED, INITIALIZED, NOT_INITIALIZED, REJECTED, RESET, TOO_OLD,
                  EkfEstimate, KindStats, OwnStateEKF)
from .ewma_baseline import EwmaBaseline, EwmaEstimate
from .measurements import (CubeFixMeasurement, CubeRelativeMeasurement, GpsPositionMeasurement,
                           GpsVelocityMeasurement, HeadingMeasurement, YawRateMeasurement)
from .motion_model import MotionInput
from .own_state_adapter import own_state_from_ekf

__all__ = [
    "CubeNoiseConfig", "EkfConfig", "EstimationConfig", "EwmaConfig", "GateConfig", "GpsNoiseConfig",
    "ImuNoiseConfig", "InitConfig", "MotionModelConfig", "ProcessNoiseConfig",
    "ACCEPTED", "INITIALIZED", "NOT_INITIALIZED", "REJECTED", "RESET", "TOO_OLD",
    "EkfEstimate", "KindStats", "OwnStateEKF", "EwmaBaseline", "EwmaEstimate",
    "CubeFixMeasurement", "CubeRelativeMeasurement", "GpsPositionMeasurement",
    "GpsVelocityMeasurement", "HeadingMeasurement", "YawRateMeasurement",
    "MotionInput", "own_state_from_ekf",
]
