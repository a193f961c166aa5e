/* spflow engine: what every engine module shares -- today only the lowest
 * layer, engine/base (allocation, errors, random numbers, atomic file
 * writes).  Kept so that modules include one name for it.
 *
 * Nothing here is public API.  Internal extern symbols are named sp__*.
 */
#ifndef SPFLOW_SP_INTERNAL_H
#define SPFLOW_SP_INTERNAL_H

#include "base.h"

#endif
