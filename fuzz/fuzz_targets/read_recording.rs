//! Any bytes given to the replay reader: an error or a partial read with counts,
//! never a panic; every delivered message decodes or fails cleanly as each input type.
#![no_main]

use graspkit::ros::msgs::{GzContacts, HandContactArray, JointState, WrenchStamped};
use graspkit::record::{decode_cdr, read_messages};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let mut delivered = 0u64;
    if let Ok(report) = read_messages(data, |m| {
        delivered += 1;
        let _ = decode_cdr::<JointState>(m.data);
        let _ = decode_cdr::<HandContactArray>(m.data);
        let _ = decode_cdr::<WrenchStamped>(m.data);
        let _ = decode_cdr::<GzContacts>(m.data);
    }) {
        assert_eq!(report.messages, delivered);
        assert!(report.partial_chunk_messages <= delivered);
        let _ = report.damage_summary();
        let _ = report.to_json();
    }
});
