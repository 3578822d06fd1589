#ifndef SIM_FLASH_H
#define SIM_FLASH_H

#include "pdw_hal.h"

extern uint8_t flash[2][PDW_SLOT_BYTES];
extern long budget; /* operations left before the power goes; -1: never */

#endif
