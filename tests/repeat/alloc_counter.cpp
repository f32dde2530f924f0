// The counting operator new (tests/support/alloc_counter_impl.hpp), once in this executable.
#include "alloc_counter_impl.hpp"
