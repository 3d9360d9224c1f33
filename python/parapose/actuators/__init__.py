"""The actuators of the digital twin (``parapose.actuators``): the motor and servo models
(:mod:`.models`) and the responses of one actuator (:mod:`.responses`).

Examples
--------
>>> from parapose.actuators import NonlinearMotor, Servo, step_response
>>> response = step_response(NonlinearMotor(), 0.2, servo=Servo(), duration=2.0)
>>> t, setpoint, theta, volts = response
>>> bool(abs(theta[-1] - 0.2) < NonlinearMotor().stiction_dead_band(Servo().kp))
True
"""

from .models import MAX_SPREAD, LinearMotor, MotorModel, NonlinearMotor, Servo, actuator_set_models
from .responses import (
    ActuatorResponse,
    pulse_response,
    servo_response,
    sine_response,
    step_response,
    voltage_response,
)

__all__ = [
    "MAX_SPREAD",
    "ActuatorResponse",
    "LinearMotor",
    "MotorModel",
    "NonlinearMotor",
    "Servo",
    "actuator_set_models",
    "pulse_response",
    "servo_response",
    "sine_response",
    "step_response",
    "voltage_response",
]
