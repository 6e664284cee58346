//! The virtual drive cabinet: the firmware's HAL traits implemented over plant-sim state.
