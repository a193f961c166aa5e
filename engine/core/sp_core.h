/* spflow engine: the time-step core -- grid, FFT, fluid and smoothed
 * profile (one header per module; this one includes them all). */
#ifndef SPFLOW_SP_CORE_H
#define SPFLOW_SP_CORE_H

#include "fft.h"
#include "fluid.h"
#include "grid.h"
#include "profile.h"
#include "thermal.h"

#endif
