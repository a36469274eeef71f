// A counting global operator new for tests that prove a hot path allocates nothing.
// Link tests/testing/counting_allocator.cpp into the test executable (it replaces the
// global allocation functions for the whole executable, so only where it is wanted):
//   target_sources(test_MODULE PRIVATE ${PROJECT_SOURCE_DIR}/tests/testing/counting_allocator.cpp)
#pragma once

namespace handpose::testing {

// Heap allocations (every form of operator new) made by this process so far.
long AllocationCount();

}  // namespace handpose::testing
