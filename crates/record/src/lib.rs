//! ridesim-record (in progress).
