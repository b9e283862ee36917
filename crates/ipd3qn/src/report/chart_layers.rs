//! `chart.geojson`: what a map of a route needs besides the route, in lon/lat (RFC 7946):
//! the chart's bounding box, the land polygons it was made from, and the current as arrows.
//! `plan` writes it beside `path.geojson` on a georeferenced chart, and `report` draws both.

use geojson::{Feature, Geometry, JsonObject, JsonValue};

use crate::env::GridMap;
use crate::env::usv::current::CurrentField;
use crate::map::coast::Land;

/// Arrows on a lattice of about this many points along the chart's longer side.
const ARROWS_PER_SIDE: usize = 16;

fn feature(geometry: Geometry, properties: &[(&str, JsonValue)]) -> Feature {
    let properties: JsonObject = properties.iter().map(|(k, v)| (k.to_string(), v.clone())).collect();
    Feature {
        bbox: None,
        geometry: Some(geometry),
        id: None,
        properties: Some(properties),
        foreign_members: None,
    }
}

/// The chart's layers, or `None` when the chart has no georeference. `cell_m` is the
/// env's cell size (the chart's own on a georeferenced chart); `current` the field of the
/// episode (none for the maze).
pub fn chart_geojson(
    map: &GridMap,
    land: Option<&Land>,
    current: Option<&CurrentField>,
    cell_m: f64,
) -> Option<String> {
    let georef = map.georef.as_ref()?;
    let [w, s, e, n] = georef.bbox;
    let mut features = vec![feature(
        Geometry::new_polygon(vec![vec![vec![w, s], vec![e, s], vec![e, n], vec![w, n], vec![w, s]]]),
        &[
            ("role", "chart".into()),
            ("source", map.source.clone().into()),
            ("cell_m", georef.cell_m.into()),
            ("columns", map.width().into()),
            ("rows", map.height().into()),
        ],
    )];
    for polygon in land.map_or(&[][..], |l| &l.polygons[..]) {
        let ring = |r: &geo::LineString<f64>| r.0.iter().map(|c| vec![c.x, c.y]).collect::<Vec<_>>();
        let mut rings = vec![ring(polygon.exterior())];
        rings.extend(polygon.interiors().iter().map(ring));
        features.push(feature(Geometry::new_polygon(rings), &[("role", "land".into())]));
    }
    if let Some(field) = current {
        features.extend(current_arrows(map, field, cell_m));
    }
    Some(crate::map::route::feature_collection_text(features))
}

/// The current as arrows on a lattice over the water: each a LineString from the lattice
/// point along the flow to the tip, then the head's two barbs, one lattice spacing long at 1 m/s (as in the track figures), with
/// its speed and the compass direction it flows toward.
fn current_arrows(map: &GridMap, field: &CurrentField, cell_m: f64) -> Vec<Feature> {
    let Some(georef) = &map.georef else { return Vec::new() };
    let (h, w) = (map.height(), map.width());
    let every = (h.max(w) / ARROWS_PER_SIDE).max(1);
    let spacing = every as f64 * cell_m;
    let mut arrows = Vec::new();
    for r in (every / 2..h).step_by(every) {
        for c in (every / 2..w).step_by(every) {
            if map.is_blocked((r, c)) {
                continue;
            }
            let (north, east) = ((h - r) as f64 * cell_m - 0.5 * cell_m, (c as f64 + 0.5) * cell_m);
            let (vn, ve) = field.at(north, east);
            let speed = vn.hypot(ve);
            if speed < 1e-6 {
                continue;
            }
            let (tn, te) = (north + vn * spacing, east + ve * spacing);
            // The head: two barbs a quarter of the arrow long, 30 degrees off its line.
            let barb = |turn: f64| {
                let (s, c) = (vn.atan2(ve) + std::f64::consts::PI + turn).sin_cos();
                let l = 0.25 * speed * spacing;
                georef.ned_to_lonlat(tn + l * s, te + l * c)
            };
            let [from, to, left, right] = [
                georef.ned_to_lonlat(north, east),
                georef.ned_to_lonlat(tn, te),
                barb(std::f64::consts::FRAC_PI_6),
                barb(-std::f64::consts::FRAC_PI_6),
            ];
            let toward_deg = ve.atan2(vn).to_degrees().rem_euclid(360.0);
            arrows.push(feature(
                Geometry::new_line_string(vec![
                    vec![from.0, from.1],
                    vec![to.0, to.1],
                    vec![left.0, left.1],
                    vec![to.0, to.1],
                    vec![right.0, right.1],
                ]),
                &[
                    ("role", "current".into()),
                    ("speed_mps", ((speed * 1000.0).round() / 1000.0).into()),
                    ("toward_deg", toward_deg.round().into()),
                ],
            ));
        }
    }
    arrows
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_uniform_current_gives_arrows_toward_its_direction_over_water_only() {
        // A chart without a georeference has no layers.
        let plain = crate::map::GridMap::parse("S..\n.#.\n..G\n", "plain.txt").unwrap();
        assert!(chart_geojson(&plain, None, None, 1000.0).is_none());
        let chart = crate::map::GridMap::load(std::path::Path::new(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../../maps/coast/zhoushan-1000m.txt"
        )))
        .unwrap();
        let field = CurrentField {
            uniform: (0.0, 0.5),
            vortices: Vec::new(),
            grid: None,
        };
        let text = chart_geojson(&chart, None, Some(&field), 1000.0).unwrap();
        let geojson::GeoJson::FeatureCollection(fc) = text.parse().unwrap() else {
            panic!()
        };
        assert_eq!(fc.features[0].property("role").unwrap(), "chart");
        let arrows: Vec<_> = fc
            .features
            .iter()
            .filter(|f| f.property("role").unwrap() == "current")
            .collect();
        assert!(arrows.len() > 50, "{}", arrows.len());
        let georef = chart.georef.as_ref().unwrap();
        for a in arrows {
            assert_eq!(a.property("toward_deg").unwrap(), 90.0);
            assert_eq!(a.property("speed_mps").unwrap(), 0.5);
            let line: geo::LineString<f64> = a.geometry.clone().unwrap().try_into().unwrap();
            // From water, eastward (same latitude, larger longitude).
            let cell = georef.cell_of(line.0[0].x, line.0[0].y).unwrap();
            assert!(!chart.is_blocked(cell));
            assert!((line.0[1].y - line.0[0].y).abs() < 1e-9 && line.0[1].x > line.0[0].x);
            // The barbs point back, one north and one south of the line.
            let (tip, l, r) = (line.0[1], line.0[2], line.0[4]);
            assert!(l.x < tip.x && r.x < tip.x && (l.y - tip.y) * (r.y - tip.y) < 0.0);
        }
    }
}
