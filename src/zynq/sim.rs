//! Bus-functional co-simulation of the wrappers with the C driver (filled in below).
