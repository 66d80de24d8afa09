// The stack's topic types as one-line JSON objects (mpog-monitor echo): every field by its IDL
// name, nested structs as objects, sequences and arrays as arrays. GameModes' per-mode nominals
// (nominal_x, nominal_u) are summarised by their lengths (`<field>_len`); every other field is
// printed. Doubles with 10 significant digits; non-finite values as null. No DDS.
#pragma once

#include <string>

#include "BeliefTopic.h"
#include "EgoPlanTopic.h"
#include "GameModesTopic.h"
#include "TrackerStatusTopic.h"
#include "VehicleStateTopic.h"

namespace mpog::services {

std::string to_json(const msg::VehicleState& s);
std::string to_json(const msg::TrackerStatus& s);
std::string to_json(const msg::Belief& b);
std::string to_json(const msg::EgoPlan& p);
std::string to_json(const msg::GameModes& m);
std::string to_json(const msg::LoopStats& l);

// A double as JSON (null when not finite).
std::string json_number(double v);
// A string as a JSON string literal (quotes, backslashes and control characters escaped).
std::string json_string(const std::string& s);

}  // namespace mpog::services
