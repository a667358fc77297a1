mvhsi_add_gtest(test_core_base SOURCES atomic_file_test.cpp clock_test.cpp sha256_test.cpp hash_chain_test.cpp LIBS mvhsi_base)
