//! (packing)
