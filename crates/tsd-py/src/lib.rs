//! Python bindings of tsd.
