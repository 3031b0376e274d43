"""How the fleet senses, talks and acts: navigation sensors and filters, acoustic links, thrusters.

Plain numpy (the filter's hot path in `kernels.nav`). One interface per swappable part:

- `sensors.Sensor`: a device (IMU, heading, depth, DVL, USBL, load cell) sampled from the true state;
- `pipeline.Navigator`: what the fleet knows of its state (`IdealNavigation`, `FilterNavigation`);
- `comms.AcousticNetwork`: the links between the vehicles (rate, delay, loss, packet size);
- `thrusters.Thrusters`: allocation of τ̄ to the thrusters and their dynamics.

`pipeline.Sensing` puts them together for the sim loop: the true state in, each controller's
`Measurement` out (README.md in this folder: the parts, their units, and how to add one).
"""

from uuvtransport.sensing.pipeline import Sensing, SensingTick, make_sensing, sensing_enabled

__all__ = ["Sensing", "SensingTick", "make_sensing", "sensing_enabled"]
