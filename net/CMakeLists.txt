# motiontrack_net: the DDS layer, the only code that includes dds/dds.h.
# The topics come from net/motiontrack.idl through idlc.
idlc_generate(TARGET motiontrack_idl FILES motiontrack.idl WARNINGS no-implicit-extensibility)
add_library(motiontrack_net
  client.cpp
  command_budget.cpp
  command_server.cpp
  heap_use.cpp
  participant.cpp
  preview.cpp
  publisher.cpp
  track_json.cpp)
target_link_libraries(motiontrack_net PUBLIC motiontrack_settings nlohmann_json::nlohmann_json PRIVATE motiontrack_idl CycloneDDS::ddsc)
target_compile_definitions(motiontrack_net PRIVATE MOTIONTRACK_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
# DDS Security's plugins (Debian keeps them in a folder of their own).
find_file(MOTIONTRACK_DDS_SECURITY_AUTH libdds_security_auth.so
  PATHS /usr/lib/${CMAKE_LIBRARY_ARCHITECTURE}/libddsc0debian /usr/lib/${CMAKE_LIBRARY_ARCHITECTURE}
        /usr/local/lib NO_DEFAULT_PATH)
set(security_plugins "")
if(MOTIONTRACK_DDS_SECURITY_AUTH)
  get_filename_component(security_plugins ${MOTIONTRACK_DDS_SECURITY_AUTH} DIRECTORY)
endif()
set_source_files_properties(participant.cpp PROPERTIES
  COMPILE_DEFINITIONS MOTIONTRACK_DDS_SECURITY_PLUGINS="${security_plugins}")
