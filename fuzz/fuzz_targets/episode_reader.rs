//! Any bytes: the episode reader returns an error or an episode, never panics or aborts.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let _ = dexlfd_datasets::episode::parse_episode(data, std::path::Path::new("fuzz.mcap"));
});
