//! The parsers never panic: on any input they parse or return an error.

use ipd3qn::config::{ConfigSource, Overrides, Plan, parse_set};
use ipd3qn::env::{GridMap, parse_scenarios};
use proptest::prelude::*;

proptest! {
    #![proptest_config(ProptestConfig::with_cases(500))]

    #[test]
    fn map_parser_never_panics(text in ".{0,200}") {
        let _ = GridMap::parse(&text, "fuzz");
    }

    #[test]
    fn map_parser_on_chart_like_input(text in "[.#SG;\n\r x]{0,120}") {
        if let Ok(map) = GridMap::parse(&text, "fuzz") {
            prop_assert!(map.height() > 0 && map.width() > 0);
            // S and G are optional (the flags can give them), but found when there.
            let rows = || text.split('\n').filter(|l| !l.starts_with(';'));
            prop_assert_eq!(map.start.is_some(), rows().any(|l| l.contains('S')));
            prop_assert_eq!(map.goal.is_some(), rows().any(|l| l.contains('G')));
            if let Some(s) = map.start {
                prop_assert!(s.0 < map.height() && s.1 < map.width() && !map.is_blocked(s));
            }
        }
    }

    #[test]
    fn moving_ai_parser_never_panics(h in 0usize..5, w in 0usize..5, body in "[.@TGSW\n]{0,40}") {
        let _ = GridMap::parse(&format!("type octile\nheight {h}\nwidth {w}\nmap\n{body}"), "fuzz");
    }

    #[test]
    fn scenario_parser_never_panics(text in "(version 1\n)?([0-9a-z.\t]{0,30}\n){0,4}") {
        let _ = parse_scenarios(&text, "fuzz");
    }

    #[test]
    fn config_loader_never_panics(text in "(\\[(env|agent|train|presets\\.soft|convergence)\\]\n)?([a-z_]{1,10} = [-0-9a-z\".\\[\\]]{0,8}\n){0,5}") {
        let source = ConfigSource { text: format!("[env]\nname = \"maze\"\n{text}"), name: "fuzz.toml".into() };
        let _ = Plan::resolve(&source, &Overrides::default());
    }

    #[test]
    fn set_parser_never_panics(set in ".{0,60}") {
        let _ = parse_set(&set);
        let source = ConfigSource { text: "[env]\nname = \"maze\"\n".into(), name: "fuzz.toml".into() };
        let _ = Plan::resolve(&source, &Overrides { sets: vec![set], ..Overrides::default() });
    }
}
