//! The drive process and its serial backend on a pseudo-terminal.
//!
//! One test binary for the crate (each file a module): the workspace links OpenCV,
//! iceoryx2 and Zenoh once per binary, not once per file.

mod drive_process;
mod serial_pty;
