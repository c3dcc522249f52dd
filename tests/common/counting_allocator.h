// A counting replacement of the global operator new (and, outside ASan, of malloc, which Eigen
// uses), linked into the test programs of tests/CMakeLists.txt's DYNID_COUNTED_ALLOCATION_MODULES
// to prove that steady-state training steps and inference allocate nothing.
#ifndef DYNID_TESTS_COMMON_COUNTING_ALLOCATOR_H_
#define DYNID_TESTS_COMMON_COUNTING_ALLOCATOR_H_

namespace dynid::test_support {

// Number of calls to any global operator new since the program started.
long AllocationCount();

}  // namespace dynid::test_support

#endif  // DYNID_TESTS_COMMON_COUNTING_ALLOCATOR_H_
