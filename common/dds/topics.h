// Topic names and the QoS profile (topic class) each uses; the classes are explained in
// deploy/dds/README.md. One line per topic; the type comes from idl/.
#pragma once

namespace mpog::dds {

// QoS profile names in deploy/dds/mpog_qos.xml (each is both a data_writer and a data_reader
// profile).
inline constexpr const char* kStateProfile = "state";
inline constexpr const char* kModesProfile = "modes";
inline constexpr const char* kPlanProfile = "plan";
inline constexpr const char* kLatchedProfile = "latched";

// mpog::msg::VehicleState, one instance per car, 100 Hz.
inline constexpr const char* kVehicleStateTopic = "mpog/vehicle_state";

}  // namespace mpog::dds
