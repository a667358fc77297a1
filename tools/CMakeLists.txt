add_subdirectory(mvhsi)
