//! The reply parsers on random input: no panic, and tolerated variants keep their meaning.

use proptest::prelude::*;
use safegpt_llm::parse::{GlobalReply, OnDeviceReply, parse_global, parse_on_device};

const SECTORS: [&str; 4] = ["east", "north", "west", "south"];

fn wrap(core: String, style: u8) -> String {
    match style % 6 {
        0 => core,
        1 => format!("Sure, here it is.\n{core}\nHope that helps!"),
        2 => format!("```\n{core}\n```"),
        3 => core.to_uppercase(),
        4 => format!("  {core}  "),
        _ => format!("{core}."),
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 2000, ..ProptestConfig::default() })]

    #[test]
    fn arbitrary_text_never_panics(text in ".{0,200}") {
        let _ = parse_global(&text, &SECTORS);
        let _ = parse_on_device(&text);
    }

    #[test]
    fn arbitrary_bytes_never_panic(bytes in proptest::collection::vec(any::<u8>(), 0..300)) {
        let text = String::from_utf8_lossy(&bytes);
        let _ = parse_global(&text, &SECTORS);
        let _ = parse_on_device(&text);
    }

    #[test]
    fn mutated_replies_never_panic(pos in 0usize..40, insert in ".{0,5}") {
        for base in ["Decision: go_to_sector_east", "Action Plan: move_to_customer(17)", "{\"action\": \"move_to_customer\", \"customer\": 3}"] {
            let cut = pos.min(base.len());
            let cut = (0..=cut).rev().find(|&i| base.is_char_boundary(i)).unwrap_or(0);
            let text = format!("{}{}{}", &base[..cut], insert, &base[cut..]);
            let _ = parse_global(&text, &SECTORS);
            let _ = parse_on_device(&text);
        }
    }

    #[test]
    fn tolerated_global_variants_keep_their_meaning(sector in 0usize..4, style in any::<u8>()) {
        let text = wrap(format!("Decision: go_to_sector_{}", SECTORS[sector]), style);
        prop_assert_eq!(parse_global(&text, &SECTORS), GlobalReply::Sector(sector));
    }

    #[test]
    fn tolerated_on_device_variants_keep_their_meaning(id in 0u32..100_000, style in any::<u8>()) {
        let text = wrap(format!("Action Plan: move_to_customer({id})"), style);
        prop_assert_eq!(parse_on_device(&text), OnDeviceReply::MoveTo(id));
    }
}
