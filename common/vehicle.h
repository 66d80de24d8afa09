// The 1/10-scale car's constants (F1TENTH chassis and its vesc.yaml): the one source of every
// default that names them. A run's values come from its scenario file (common/scenario.h,
// ScenarioVehicle, whose defaults are these), which the entry points pass down; the structs that
// carry them (BicycleParams, CarCostParams, hw::VescClientConfig, sim::VescEmulatorConfig, the
// tracker's and the plant's parameters) default to these too.
#pragma once

namespace mpog::vehicle {

inline constexpr double kWheelbaseM = 0.33;
inline constexpr double kMaxSteerRad = 0.42;  // the servo's limit
inline constexpr double kRadiusM = 0.3;       // collision: centre distance below twice this
// Two cars touch when their centres are closer than this (every car has the scenario's one
// radius): the one rule of the plant, the recorder, the simulator, the tracker's gap, the
// scenario's start check and the game's contact distance.
inline constexpr double contact_distance_m(double radius_m) {
  return 2.0 * radius_m;
}
// erpm = gain * speed + offset; servo = gain * angle + offset (vesc.yaml).
inline constexpr double kSpeedToErpmGain = 4614.0;
inline constexpr double kSpeedToErpmOffset = 0.0;
inline constexpr double kSteeringAngleToServoGain = -1.2135;
inline constexpr double kSteeringAngleToServoOffset = 0.5304;
// The VESC's command timeout (its app configuration: Timeout, Timeout Brake Current), chosen so
// that a dead tracker stops the car rather than letting it coast: the tracker commands at the
// state rate (100 Hz, a fallback tick after 15 ms), so 0.2 s is 13 missed ticks, never a hiccup;
// then 5 A of braking: on the emulated motor (docs/plant.md) 1.5 m/s^2 on top of its drag (0.3
// m/s^2 + v / 4 s), 2.35 m/s^2 at 2.2 m/s: no harder than the 2.5 m/s^2 that the other cars'
// safety layers assume of a car ahead (8 A, 3.1 m/s^2, let a close follower graze it in the
// fault campaign). A car at 2 m/s stands within about 1.1 s of its tracker's last command, where
// the firmware's 0.5 s and coasting took 4.7 s.
inline constexpr double kVescTimeoutS = 0.2;
inline constexpr double kVescTimeoutBrakeCurrentA = 5.0;

}  // namespace mpog::vehicle
