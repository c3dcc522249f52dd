// A counting replacement of the global operator new for the dynid_ad_tests program, used to
// prove that steady-state training steps and inference allocate nothing.
#ifndef DYNID_TESTS_AD_COUNTING_ALLOCATOR_H_
#define DYNID_TESTS_AD_COUNTING_ALLOCATOR_H_

namespace dynid::ad::test_support {

// Number of calls to any global operator new since the program started.
long AllocationCount();

}  // namespace dynid::ad::test_support

#endif  // DYNID_TESTS_AD_COUNTING_ALLOCATOR_H_
