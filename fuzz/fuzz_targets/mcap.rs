#![no_main]
libfuzzer_sys::fuzz_target!(|data: &[u8]| hil_fuzz_bodies::records::mcap(data));
