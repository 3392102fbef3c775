//! The `wheelbot` command line.
