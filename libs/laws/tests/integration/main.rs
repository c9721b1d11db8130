//! The laws' fail-safe holds and step 2's crossing.
//!
//! One test binary for the crate (each file a module): the workspace links OpenCV,
//! iceoryx2 and Zenoh once per binary, not once per file.

mod fail_safe;
mod step2_crossing;
