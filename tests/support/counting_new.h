// Counting the global allocations of a test executable: linking tests/support/counting_new.cpp
// into it replaces the global operator new (every form: plain, nothrow; arrays call these) and
// operator delete with malloc/free versions that count each allocation.
#pragma once

namespace deform::testing {

/// Allocations through operator new so far in this process.
long allocation_count();

}  // namespace deform::testing
