//! Fuzzes light and material validation with arbitrary f32 bit patterns,
//! followed by frames through Lantern's CPU stages: no panic, and no NaN or
//! infinity in the light, object and frame records the GPU would read. The
//! body (and the input layout) is `lantern_tests::fuzz::lights_frame`.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    lantern_tests::fuzz::lights_frame(data, None);
});
