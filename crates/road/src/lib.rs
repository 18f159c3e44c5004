//! ridesim-road (in progress).
