// Topic names and the QoS profile (topic class) each uses; the classes are explained in
// deploy/dds/README.md. One line per topic; the type comes from idl/.
#pragma once

#include <string>

namespace mpog::dds {

// QoS profile names in deploy/dds/mpog_qos.xml (each is both a data_writer and a data_reader
// profile).
inline constexpr const char* kStateProfile = "state";
inline constexpr const char* kModesProfile = "modes";
inline constexpr const char* kPlanProfile = "plan";
inline constexpr const char* kTelemetryProfile = "telemetry";
inline constexpr const char* kLatchedProfile = "latched";
// Data reader profile only: best-effort, volatile, no deadline (mpog-monitor's readers).
inline constexpr const char* kMonitorProfile = "monitor";
// Data reader profile only: as kMonitorProfile with a deep history (mpog-monitor record's readers).
inline constexpr const char* kRecordProfile = "record";
// mpog-monitor record --reliable / play --reliable: a lossless copy between the two only.
inline constexpr const char* kRecordReliableProfile = "record_reliable";
inline constexpr const char* kReplayReliableProfile = "replay_reliable";

// mpog::msg::VehicleState, one instance per car, 100 Hz.
inline constexpr const char* kVehicleStateTopic = "mpog/vehicle_state";
// mpog::msg::GameModes, one instance per ego car, 10 Hz (kModesProfile).
inline constexpr const char* kGameModesTopic = "mpog/game_modes";
// mpog::msg::EgoPlan, 50 Hz (kPlanProfile): a topic per car, "mpog/ego_plan/carK" (one instance,
// car K's), so that DDS Security's permissions, which grant topics and partitions but not keys,
// can let car K's planner alone publish car K's plans and car K's tracker alone read them
// (docs/operations.md, "DDS Security"). kEgoPlanTopic is the names' common prefix.
inline constexpr const char* kEgoPlanTopic = "mpog/ego_plan";
inline std::string ego_plan_topic(int car) {
  return std::string(kEgoPlanTopic) + "/car" + std::to_string(car);
}
// mpog::msg::Belief, one instance per car, 50 Hz (kTelemetryProfile).
inline constexpr const char* kBeliefTopic = "mpog/belief";
// mpog::msg::TrackerStatus, one instance per car, 100 Hz (kTelemetryProfile).
inline constexpr const char* kTrackerStatusTopic = "mpog/tracker_status";

}  // namespace mpog::dds
