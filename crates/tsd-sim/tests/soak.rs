//! A short soak over the SLE and the bundled maps finds nothing.

use tsd_decomp::Map;
use tsd_sim::soak;

#[test]
fn a_short_soak_over_every_bundled_map_finds_no_violation() {
    let maps: Vec<Map> = Map::bundled_names()
        .into_iter()
        .map(|n| Map::bundled(n).expect("bundled maps load"))
        .collect();
    let report = soak(&maps, 20_000, 7);
    assert_eq!(report.steps, 20_000);
    assert_eq!(report.maps.len(), maps.len() + 1);
    assert!(report.passed(), "violations: {:#?}", report.violations);
    for m in &report.maps {
        assert!(m.episodes > 1, "{}: only {} episodes", m.map, m.episodes);
    }
}
