//! IGES writer.
