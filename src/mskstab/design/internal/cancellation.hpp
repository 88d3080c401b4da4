#pragma once
// The back ends' care for a stop requested inside a callback (design/nlopt_backend.cpp,
// design/ipopt_backend.cpp).
#include "mskstab/design/problem.hpp"

namespace mskstab::design::internal {

// The problem with every callback wrapped so that a Cancelled it throws sets `cancelled` before it
// goes on: NLopt and Ipopt catch a callback's exception and end the solve as a failure, and the
// back ends raise Cancelled again when the flag is set.
Problem noting_cancellation(const Problem& p, bool& cancelled);

}  // namespace mskstab::design::internal
