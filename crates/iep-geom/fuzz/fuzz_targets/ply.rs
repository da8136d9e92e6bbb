#![no_main]
//! The PLY reader on arbitrary bytes.

#[path = "reader.rs"]
mod reader;

libfuzzer_sys::fuzz_target!(|data: &[u8]| reader::read(data, "ply"));
