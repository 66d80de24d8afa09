# nodes/: the stack's behaviour, one place. The farm, the planner, the tracker and the merge
# recorder, each a class that takes and returns the core messages of nodes/types.h: no DDS, no
# generated topic types, no clock of their own. The services wrap them in DDS (services/), the
# simulator composes them in process (sim/).
mpog_library(mpog_node_types SOURCES messages.cc DEPS mpog_cars mpog_runtime)
mpog_library(mpog_farm_node SOURCES farm_node.cc DEPS mpog_node_types mpog_planner)
mpog_library(mpog_planner_node SOURCES planner_node.cc DEPS mpog_node_types mpog_planner)
mpog_library(mpog_tracker_node SOURCES tracker_node.cc DEPS mpog_node_types mpog_vesc_client)
mpog_library(mpog_merge_recorder SOURCES merge_recorder.cc oscillation.cc DEPS mpog_node_types)
mpog_library(mpog_node_setup SOURCES setup.cc
  DEPS mpog_farm_node mpog_planner_node mpog_tracker_node mpog_merge_scenario mpog_cars_setup)

# No node library may reach Fast DDS, Fast CDR or the generated topic types, directly or through
# a dependency: the configure step fails naming the path.
mpog_forbid_link_deps(TARGETS mpog_node_types mpog_farm_node mpog_planner_node mpog_tracker_node
  mpog_merge_recorder mpog_node_setup FORBIDDEN mpog_idl mpog_dds fastrtps fastcdr)
