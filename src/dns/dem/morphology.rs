//! (morphology)
