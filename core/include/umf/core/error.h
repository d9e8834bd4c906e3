// The error types live beside the skeleton so that retarget/ (which does not
// depend on core/) throws the same errors.
#pragma once

#include "umf/error.h"
