//! Output observers: MCAP streaming for Foxglove.
