//! The closed-loop simulator: the paper's tables, the singular cases, the view guard.
//!
//! One test binary for the crate (each file a module): the workspace links OpenCV,
//! iceoryx2 and Zenoh once per binary, not once per file.

mod closed_loop;
mod singular_cases;
mod view_guard;
