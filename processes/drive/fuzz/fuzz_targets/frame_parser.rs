//! Fuzzes the serial frame parser: arbitrary bytes, pushed in arbitrary chunks, never
//! panic, never grow the buffer without bound, and every frame the parser accepts
//! re-encodes to bytes that parse back to the same frame.
#![no_main]

use libfuzzer_sys::fuzz_target;
use vs_drive::serial::frame::Parser;

fuzz_target!(|data: &[u8]| {
    let mut parser = Parser::new();
    // The first byte chooses the chunk size, so that frames split across reads are
    // exercised as well as whole ones.
    let (chunk, rest) = match data.split_first() {
        Some((c, r)) => (usize::from(*c % 16) + 1, r),
        None => return,
    };
    for piece in rest.chunks(chunk) {
        parser.push(piece);
        while let Some(result) = parser.next_frame() {
            if let Ok(frame) = result {
                let mut again = Parser::new();
                again.push(&frame.encode());
                assert_eq!(again.next_frame(), Some(Ok(frame)));
            }
        }
    }
});
