# Hardware interfaces: the CAN bus (socketcan / udp / mem backends), the VESC protocol and client.
# No DDS and no logging library here: the real-time path returns statuses and counters.

# Pure codecs (no I/O): CAN frames and filters, their cansend / candump -L text, the cannelloni UDP
# format, the VESC protocol.
mpog_library(mpog_hw_codec SOURCES can_frame.cc can_log.cc cannelloni.cc vesc.cc DEPS mpog_check)
# The bus interface, open_can_bus() and the three backends.
mpog_library(mpog_can_bus
  SOURCES can_bus.cc posix_io.cc mem_bus.cc socketcan_bus.cc udp_bus.cc
  DEPS mpog_hw_codec mpog_check Threads::Threads)
# The motor-controller client (speed / steering in, SET_RPM / servo out, STATUS back).
mpog_library(mpog_vesc_client SOURCES vesc_client.cc DEPS mpog_can_bus mpog_hw_codec mpog_check)

mpog_executable(mpog-can SOURCES can_tool_main.cc DEPS mpog_can_bus mpog_hw_codec mpog_cli)
