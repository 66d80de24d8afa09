// The backends behind open_can_bus() (internal to hw/; use open_can_bus).
#pragma once

#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>

#include "hw/can_bus.h"

namespace mpog::hw::internal {

std::unique_ptr<CanBus> open_socketcan_bus(const std::string& uri, const std::string& iface,
                                           const CanBusOptions& options);
std::unique_ptr<CanBus> open_udp_bus(const std::string& uri, uint32_t group_ipv4, uint16_t port,
                                     const CanBusOptions& options);
std::unique_ptr<CanBus> open_udp_link(const std::string& uri, const CanUri& endpoints,
                                      const CanBusOptions& options);
std::unique_ptr<CanBus> open_mem_bus(const std::string& uri, const std::string& name,
                                     const CanBusOptions& options);
// The names in the mem: registry: the live buses' and those closed since the last open (tests).
std::size_t mem_bus_names();

}  // namespace mpog::hw::internal
