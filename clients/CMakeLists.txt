# Programs that talk to mvhsid over the public API only (mvhsi_proto).
add_subdirectory(mvhsictl)
