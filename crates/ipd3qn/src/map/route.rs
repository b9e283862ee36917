//! Routes back in lon/lat: `path.geojson`, a FeatureCollection of LineStrings (RFC 7946:
//! WGS84, longitude first), which QGIS and geojson.io open as it is.

use geojson::{Feature, FeatureCollection, Geometry, JsonObject, JsonValue};

use crate::map::Cell;
use crate::map::GeoRef;

/// One line of the file: its positions (lon, lat) and properties.
#[derive(Debug, Clone)]
pub struct RouteLine {
    pub lonlat: Vec<[f64; 2]>,
    pub properties: JsonObject,
}

impl RouteLine {
    /// A line through the centres of `cells`.
    pub fn through_cells(georef: &GeoRef, cells: &[Cell]) -> RouteLine {
        RouteLine {
            lonlat: cells.iter().map(|&c| georef.cell_centre(c).into()).collect(),
            properties: JsonObject::new(),
        }
    }

    /// A line through points of the vessel's frame (`[north, east]` metres from the chart's
    /// south-west corner).
    pub fn through_ned(georef: &GeoRef, points: impl IntoIterator<Item = [f64; 2]>) -> RouteLine {
        RouteLine {
            lonlat: points
                .into_iter()
                .map(|[n, e]| georef.ned_to_lonlat(n, e).into())
                .collect(),
            properties: JsonObject::new(),
        }
    }

    /// Sets a property.
    pub fn with(mut self, key: &str, value: impl Into<JsonValue>) -> RouteLine {
        self.properties.insert(key.to_string(), value.into());
        self
    }
}

/// The GeoJSON text of `lines`, one Feature each, in order (the route first, then the
/// reference shortest path).
pub fn routes_geojson(lines: &[RouteLine]) -> String {
    let features: Vec<Feature> = lines
        .iter()
        .map(|line| {
            // A LineString needs two positions: a route that never moved repeats its start.
            let mut positions = line.lonlat.clone();
            if positions.len() == 1 {
                positions.push(positions[0]);
            }
            Feature {
                bbox: None,
                geometry: Some(Geometry::new_line_string(positions)),
                id: None,
                properties: Some(line.properties.clone()),
                foreign_members: None,
            }
        })
        .collect();
    feature_collection_text(features)
}

/// A FeatureCollection of `features` as GeoJSON text, with a final newline (`path.geojson`,
/// `chart.geojson`).
pub fn feature_collection_text(features: Vec<Feature>) -> String {
    let collection = FeatureCollection {
        bbox: None,
        features,
        foreign_members: None,
    };
    let mut text = geojson::GeoJson::from(collection).to_string();
    text.push('\n');
    text
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_file_parses_back_with_its_points_and_properties() {
        let g = GeoRef::new([121.85, 29.75, 122.45, 30.25], 1000.0).unwrap();
        let route = RouteLine::through_cells(&g, &[(1, 1), (1, 2), (2, 3)])
            .with("algorithm", "IPD3QN")
            .with("seed", 3);
        let one = RouteLine::through_cells(&g, &[(4, 4)]);
        let text = routes_geojson(&[route, one]);
        let back: geojson::GeoJson = text.parse().unwrap();
        let geojson::GeoJson::FeatureCollection(fc) = back else {
            panic!("{text}")
        };
        assert_eq!(fc.features.len(), 2);
        let line: geo::LineString<f64> = fc.features[0].geometry.clone().unwrap().try_into().unwrap();
        let (lon, lat) = g.cell_centre((1, 1));
        assert_eq!(line.0[0], geo::coord! { x: lon, y: lat });
        assert_eq!(g.cell_of(line.0[2].x, line.0[2].y), Some((2, 3)));
        assert_eq!(fc.features[0].property("algorithm").unwrap(), "IPD3QN");
        let single: geo::LineString<f64> = fc.features[1].geometry.clone().unwrap().try_into().unwrap();
        assert_eq!(single.0.len(), 2);
    }
}
