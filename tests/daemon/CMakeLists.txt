# Daemon internals without gRPC: storage, catalogue, reconciliation, sequencer, config.
mvhsi_add_gtest(test_daemon
  SOURCES storage/tiff_io_test.cpp storage/storage_test.cpp sequencer/sequencer_test.cpp
          config/daemon_config_test.cpp
  LIBS mvhsi_daemon_core)
