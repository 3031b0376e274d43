"""[navigation], [sensors.*], [comms], [thrusters]: sensing, links and thrusters (off by default), and their
rules."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING

from uuvtransport.config.fields import (
    COORD_LIMIT_M,
    ScenarioError,
    Vec3,
    _f,
)
from uuvtransport.fleet import (
    N_VEHICLES,
)

if TYPE_CHECKING:
    from uuvtransport.config.tables.scenario import Scenario


@dataclass(frozen=True)
class NavigationConfig:
    """What the controllers are told of the fleet's state (docs/model.md, "Sensing, links and thrusters").

    `kind = "ideal"` (the default, the paper's assumption): the exact state from the physics every tick.
    `kind = "filter"`: each vehicle runs an error-state Kalman filter (15 states: position, velocity,
    attitude, accelerometer and gyro biases) on its IMU, aided by its DVL, depth sensor, heading sensor
    and USBL fixes ([sensors.*]); the payload node is tracked from its own USBL fixes by a
    constant-velocity Kalman filter. The controllers and the planner get the estimate; the truth goes
    to the observers (the log, the summary) only.
    """

    kind: str = _f(
        "ideal",
        "",
        "'ideal' (the exact state, every tick) or 'filter' (each vehicle's navigation filter on its "
        "sensors).",
        choices=("ideal", "filter"),
    )
    initial_position_std_m: float = _f(
        0.2,
        "m",
        "Std of each vehicle's (and the payload's) initial position error, per axis.",
        lo=0.0,
        hi=100.0,
    )
    initial_velocity_std_m_s: float = _f(
        0.02, "m/s", "Std of the initial velocity error, per axis.", lo=0.0, hi=10.0
    )
    initial_attitude_std_deg: float = _f(
        0.5, "deg", "Std of the initial roll and pitch errors.", lo=0.0, hi=30.0
    )
    initial_heading_std_deg: float = _f(2.0, "deg", "Std of the initial heading error.", lo=0.0, hi=180.0)
    payload_accel_std_m_s2: float = _f(
        0.05,
        "m/s²",
        "The payload tracker's model: white acceleration of this std per axis (its process noise).",
        lo=0.0,
        lo_open=True,
        hi=100.0,
    )


@dataclass(frozen=True)
class ImuConfig:
    """Each vehicle's IMU at its centre of mass: gyro and accelerometer, white noise plus a random-walk bias.

    Defaults: a MEMS IMU of the Xsens MTi-1 class (datasheet: gyro noise density 0.007 °/s/√Hz, bias
    instability 10 °/h; accelerometer noise density 120 µg/√Hz, bias instability 0.03 mg); the bias walks
    are those instabilities reached in 300 s (docs/model.md). The filter propagates at this rate.
    """

    rate_hz: float = _f(
        140.0,
        "Hz",
        "Sample rate; a whole multiple of sim.control_rate_hz that divides the physics rate 1/sim.timestep_s "
        "(each sample is its interval's increments, read at the physics steps).",
        lo=1.0,
        hi=10000.0,
    )
    gyro_noise_density: float = _f(
        1.22e-4,
        "rad/s/√Hz",
        "Gyro white noise (angle random walk); per-sample std × √rate_hz.",
        lo=0.0,
        hi=1.0,
    )
    gyro_bias_std: float = _f(4.85e-5, "rad/s", "Std of each gyro axis's bias at start.", lo=0.0, hi=1.0)
    gyro_bias_walk: float = _f(2.8e-6, "rad/s/√s", "Gyro bias random walk.", lo=0.0, hi=1.0)
    accel_noise_density: float = _f(
        1.18e-3, "m/s²/√Hz", "Accelerometer white noise (velocity random walk).", lo=0.0, hi=10.0
    )
    accel_bias_std: float = _f(
        2.94e-4, "m/s²", "Std of each accelerometer axis's bias at start.", lo=0.0, hi=10.0
    )
    accel_bias_walk: float = _f(1.7e-5, "m/s²/√s", "Accelerometer bias random walk.", lo=0.0, hi=10.0)
    latency_s: float = _f(0.0, "s", "Delay from a sample to the filter.", lo=0.0, hi=1.0)
    dropout: float = _f(
        0.0, "", "Probability that a sample is lost (the filter holds the last one).", lo=0.0, hi=0.5
    )


@dataclass(frozen=True)
class HeadingConfig:
    """Each vehicle's compass/AHRS heading φ (from +x towards +y).

    Defaults: a MEMS AHRS's magnetic heading (VectorNav VN-100 / Xsens MTi-3 class: 1-2° RMS).
    """

    enabled: bool = _f(True, "", "Whether the filter gets heading readings.")
    rate_hz: float = _f(10.0, "Hz", "Sample rate.", lo=0.01, hi=1000.0)
    noise_std_deg: float = _f(1.0, "deg", "White noise std.", lo=0.0, hi=90.0)
    bias_std_deg: float = _f(
        0.0, "deg", "Std of the bias at start (residual magnetic calibration).", lo=0.0, hi=90.0
    )
    bias_walk_deg: float = _f(0.0, "deg/√s", "Bias random walk.", lo=0.0, hi=10.0)
    latency_s: float = _f(0.01, "s", "Delay from a sample to the filter.", lo=0.0, hi=10.0)
    dropout: float = _f(0.0, "", "Probability that a sample is lost.", lo=0.0, hi=1.0)


@dataclass(frozen=True)
class DepthConfig:
    """Each vehicle's pressure depth sensor, reading its centre of mass's height z.

    Defaults: a 30-bar MEMS pressure sensor of the MS5837-30BA class (datasheet: 0.2 mbar, 2 mm of water,
    resolution); 1 cm of noise allows for the flow over the port.
    """

    enabled: bool = _f(True, "", "Whether the filter gets depth readings.")
    rate_hz: float = _f(10.0, "Hz", "Sample rate.", lo=0.01, hi=1000.0)
    noise_std_m: float = _f(0.01, "m", "White noise std.", lo=0.0, hi=100.0)
    bias_std_m: float = _f(
        0.0, "m", "Std of the bias at start (atmospheric pressure, density).", lo=0.0, hi=100.0
    )
    bias_walk_m: float = _f(0.0, "m/√s", "Bias random walk.", lo=0.0, hi=10.0)
    latency_s: float = _f(0.02, "s", "Delay from a sample to the filter.", lo=0.0, hi=10.0)
    dropout: float = _f(0.0, "", "Probability that a sample is lost.", lo=0.0, hi=1.0)


@dataclass(frozen=True)
class DvlConfig:
    """Each vehicle's Doppler velocity log: its body-frame velocity over the sea floor, while in bottom lock.

    Defaults: a 1 MHz four-beam DVL of the Water Linked A50 class (datasheet: 0.05-50 m altitude, 4-26 Hz
    ping rate, ±0.1 cm/s long-term accuracy); 1 cm/s single-ping noise per axis is an estimate.
    """

    enabled: bool = _f(True, "", "Whether the filter gets DVL readings.")
    rate_hz: float = _f(5.0, "Hz", "Ping rate.", lo=0.01, hi=1000.0)
    noise_std_m_s: float = _f(0.01, "m/s", "White noise std per body axis.", lo=0.0, hi=10.0)
    latency_s: float = _f(0.05, "s", "Delay from a ping to the filter.", lo=0.0, hi=10.0)
    dropout: float = _f(0.02, "", "Probability that a ping in range gives no velocity.", lo=0.0, hi=1.0)
    seafloor_z_m: float = _f(
        -40.0,
        "m",
        "Height of the (flat) sea floor; the altitude is z − this.",
        lo=-COORD_LIMIT_M,
        hi=COORD_LIMIT_M,
    )
    min_altitude_m: float = _f(0.05, "m", "Bottom lock below this altitude is lost.", lo=0.0, hi=1e4)
    max_altitude_m: float = _f(
        50.0, "m", "Bottom lock above this altitude is lost.", lo=0.0, lo_open=True, hi=1e4
    )


@dataclass(frozen=True)
class UsblConfig:
    """Acoustic position fixes of each vehicle and of the payload, from a USBL transceiver at the surface.

    The fix's noise grows with the slant range r: std √(floor² + (fraction·r)²) per axis; it reaches the
    vehicle latency_s + 2r/sound speed after it was taken (the reply's travel, the processing and the
    telemetry back). Defaults: a compact USBL of the Water Linked Underwater GPS / Blueprint SeaTrac class
    (about 1 % of slant range; high-end systems quote 0.1 %), one fix a second.
    """

    enabled: bool = _f(True, "", "Whether the filters get USBL fixes.")
    rate_hz: float = _f(1.0, "Hz", "Fix rate (each vehicle and the payload).", lo=0.001, hi=100.0)
    noise_floor_m: float = _f(0.3, "m", "Noise std at zero range, per axis.", lo=0.0, hi=1000.0)
    noise_fraction: float = _f(0.01, "", "Noise std per metre of slant range, per axis.", lo=0.0, hi=1.0)
    latency_s: float = _f(
        1.0, "s", "Processing and telemetry delay, added to the travel time.", lo=0.0, hi=60.0
    )
    dropout: float = _f(0.1, "", "Probability that a fix is lost.", lo=0.0, hi=1.0)
    reference_m: Vec3 = _f(
        (25.0, 25.0, 60.0),
        "m",
        "The transceiver's position (a ship at the surface).",
        lo=-COORD_LIMIT_M,
        hi=COORD_LIMIT_M,
    )
    sound_speed_m_s: float = _f(1500.0, "m/s", "Speed of sound.", lo=1000.0, hi=2000.0)


@dataclass(frozen=True)
class LoadCellConfig:
    """A load cell at each vehicle's tow point, reading its cable's tension (reported in the Measurement).

    Defaults: a submersible 2 kN S-beam load cell (±0.03 % of full scale: 0.6 N).
    """

    enabled: bool = _f(True, "", "Whether the controllers get load-cell readings.")
    rate_hz: float = _f(20.0, "Hz", "Sample rate.", lo=0.01, hi=1000.0)
    noise_std_n: float = _f(0.6, "N", "White noise std.", lo=0.0, hi=1e4)
    latency_s: float = _f(0.0, "s", "Delay from a sample to the controller.", lo=0.0, hi=10.0)
    dropout: float = _f(0.0, "", "Probability that a sample is lost.", lo=0.0, hi=1.0)


@dataclass(frozen=True)
class SensorsConfig:
    """The devices each vehicle carries (used with `navigation.kind = "filter"`), one table per device."""

    noise_scale: float = _f(
        1.0,
        "",
        "Multiplies every device's noise std, bias std and bias walk (for robustness sweeps).",
        lo=0.0,
        hi=1000.0,
    )
    imu: ImuConfig = field(default_factory=ImuConfig)
    heading: HeadingConfig = field(default_factory=HeadingConfig)
    depth: DepthConfig = field(default_factory=DepthConfig)
    dvl: DvlConfig = field(default_factory=DvlConfig)
    usbl: UsblConfig = field(default_factory=UsblConfig)
    load_cell: LoadCellConfig = field(default_factory=LoadCellConfig)


@dataclass(frozen=True)
class CommsConfig:
    """Acoustic links between the vehicles (docs/model.md, "Sensing, links and thrusters").

    With `enabled`, each vehicle broadcasts its estimated state, and the surface station the payload's,
    in its own TDMA slot, `rate_hz` times a second; each packet reaches each other vehicle (or is lost,
    independently per receiver) latency_s + 8·packet_bytes/bitrate_bps + distance/sound speed after it
    was sent. A vehicle's controller sees its neighbours and the payload as last received, with their
    age (extrapolated over it by their velocities with `extrapolate`). Defaults: a low-rate acoustic
    modem (a few hundred bit/s to ~1 kbit/s, robust FSK/PSK: WHOI Micro-Modem, EvoLogics S2C classes)
    with 1 s of processing delay and 10 % packet loss.
    """

    enabled: bool = _f(False, "", "Whether the controllers see their neighbours through the links.")
    rate_hz: float = _f(0.5, "Hz", "Packets per second from each sender.", lo=0.001, hi=100.0)
    latency_s: float = _f(1.0, "s", "Processing and queueing delay of a packet.", lo=0.0, hi=60.0)
    loss: float = _f(0.1, "", "Probability that a packet is lost on its way to one receiver.", lo=0.0, hi=1.0)
    packet_bytes: int = _f(32, "B", "Packet size (state, stamp, header, checksum).", lo=1, hi=100000)
    bitrate_bps: float = _f(1000.0, "bit/s", "The modem's bit rate.", lo=1.0, hi=1e7)
    sound_speed_m_s: float = _f(1500.0, "m/s", "Speed of sound.", lo=1000.0, hi=2000.0)
    extrapolate: bool = _f(True, "", "Extrapolate a received state over its age by its velocities.")


@dataclass(frozen=True)
class ThrustersConfig:
    """Each vehicle's four stern thrusters (docs/model.md, "Sensing, links and thrusters").

    Four thrusters along the body's x axis at the stern, at ±arm_m across (port, starboard) and up and
    down (top, bottom): the sum of their thrusts is the surge force, the difference of the top and bottom
    ones the pitch torque, of the port and starboard ones the yaw torque; τ̄ is allocated to them by the
    minimum-norm pseudo-inverse. Each turns at a normalised speed n in [-1, 1] with thrust
    T = T_max·n|n| (T_max forward or reverse); n follows its command (0 inside the ESC's dead band) as a
    first-order lag, rate-limited. Electrical power max_power_w·|n|³. Defaults: Blue Robotics T200 at 16 V
    (datasheet: 5.25 kgf forward, 4.1 kgf reverse, ~390 W full throttle; Basic ESC dead band ±25 µs of
    ±400 µs); the time constant and the rate limit are estimates for a small brushless thruster.
    """

    enabled: bool = _f(
        False, "", "Whether τ̄ goes through the thrusters (else it acts at once, as commanded)."
    )
    time_constant_s: float = _f(
        0.1, "s", "First-order time constant of the rotor speed.", lo=0.0, lo_open=True, hi=10.0
    )
    max_thrust_forward_n: float = _f(51.5, "N", "Thrust at full forward speed.", lo=0.0, lo_open=True, hi=1e5)
    max_thrust_reverse_n: float = _f(40.2, "N", "Thrust at full reverse speed.", lo=0.0, lo_open=True, hi=1e5)
    deadband: float = _f(
        0.0625, "", "Speed commands below this fraction of full speed give 0.", lo=0.0, hi=0.5
    )
    max_rate_per_s: float = _f(
        8.0, "1/s", "Largest |dn/dt| (full reversal, -1 to 1, in 2/this s).", lo=0.0, lo_open=True, hi=1e4
    )
    max_power_w: float = _f(390.0, "W", "Electrical power at full speed.", lo=0.0, hi=1e6)
    arm_m: float = _f(
        0.2, "m", "Distance of each thruster from the hull's axis.", lo=0.0, lo_open=True, hi=10.0
    )


COMMS_SENDERS = N_VEHICLES + 1  # the vehicles and the surface station (the payload's track) share the channel


def comms_airtime_s(c: CommsConfig) -> float:
    """Seconds one packet occupies the acoustic channel: 8·packet_bytes / bitrate_bps."""
    return 8.0 * c.packet_bytes / c.bitrate_bps


def _check_sensing(file: str, sc: Scenario) -> None:
    """The filter steps on the IMU's clock, the control ticks on it too; the TDMA slots must fit a frame."""
    imu = sc.sensors.imu
    if sc.navigation.kind == "filter":
        ratio = imu.rate_hz / sc.sim.control_rate_hz
        per = 1.0 / (sc.sim.timestep_s * imu.rate_hz)
        if (
            abs(ratio - round(ratio)) > 1e-9
            or round(ratio) < 1
            or abs(per - round(per)) > 1e-9
            or round(per) < 1
        ):
            raise ScenarioError(
                file,
                "sensors.imu.rate_hz",
                f"expected a whole multiple of sim.control_rate_hz ({sc.sim.control_rate_hz:g} Hz) that "
                f"divides the physics rate ({1.0 / sc.sim.timestep_s:g} Hz): the IMU samples the physics "
                f"steps and the navigation filter steps on the control ticks, got {imu.rate_hz:g} Hz",
            )
        for name in ("heading", "depth", "dvl", "usbl", "load_cell"):
            dev = getattr(sc.sensors, name)
            if dev.enabled and dev.rate_hz > sc.sim.control_rate_hz * (1 + 1e-12):
                raise ScenarioError(
                    file,
                    f"sensors.{name}.rate_hz",
                    f"expected at most sim.control_rate_hz ({sc.sim.control_rate_hz:g} Hz): the aiding "
                    f"devices sample on the control clock, got {dev.rate_hz:g} Hz",
                )
    dvl = sc.sensors.dvl
    if dvl.min_altitude_m >= dvl.max_altitude_m:
        raise ScenarioError(
            file,
            "sensors.dvl.min_altitude_m",
            f"expected less than max_altitude_m ({dvl.max_altitude_m:g} m), got {dvl.min_altitude_m:g} m",
        )
    c = sc.comms
    if c.enabled:
        load = COMMS_SENDERS * c.rate_hz * comms_airtime_s(c)
        if load > 1.0:
            raise ScenarioError(
                file,
                "comms.rate_hz",
                f"expected at most {1.0 / (COMMS_SENDERS * comms_airtime_s(c)):.3g} Hz: {COMMS_SENDERS} "
                f"senders of {c.packet_bytes} B packets at {c.bitrate_bps:g} bit/s "
                f"({comms_airtime_s(c):.3g} s each) must fit in one TDMA frame, got {c.rate_hz:g} Hz",
            )
