rovdepth_test(base log_test SOURCES log_test.cpp DEPS rovdepth_base)
