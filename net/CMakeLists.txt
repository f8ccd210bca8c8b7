# motiontrack_net: the DDS layer, the only code that includes dds/dds.h.
# The topics come from net/motiontrack.idl through idlc.
idlc_generate(TARGET motiontrack_idl FILES motiontrack.idl WARNINGS no-implicit-extensibility)
add_library(motiontrack_net
  client.cpp
  command_server.cpp
  participant.cpp
  preview.cpp
  publisher.cpp)
target_link_libraries(motiontrack_net PUBLIC motiontrack_settings PRIVATE motiontrack_idl CycloneDDS::ddsc)
target_compile_definitions(motiontrack_net PRIVATE MOTIONTRACK_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
