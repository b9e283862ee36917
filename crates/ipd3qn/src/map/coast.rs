//! Charts from coastline polygons: GeoJSON land (lon/lat, WGS84) rasterised onto a
//! [`GeoRef`]'s grid.
//!
//! The rule (the one `maps/coast/*.txt` were made by): project the polygons into the grid's
//! metres ([`GeoRef::to_xy`]); a cell is land when a land polygon intersects the closed cell;
//! with a margin, also when the cell lies within `margin_m` of land. The geometry is `geo`'s
//! (`Intersects`, `Euclidean` distance, `Validation`, `MakeValid`), not our own.

use std::path::Path;

use geo::{
    BoundingRect, Distance, Euclidean, Intersects, MakeValid, MapCoords, MultiPolygon, Polygon, Rect, Validation, coord,
};

use crate::error::{Error, ParseError, Result};
use crate::map::{GridMap, georef::GeoRef};

/// Land polygons read from GeoJSON, in lon/lat.
#[derive(Debug, Clone)]
pub struct Land {
    pub polygons: Vec<Polygon<f64>>,
    /// The collection's `name` and `description`, or the file's stem.
    pub title: String,
    /// The collection's `source`, if it gives one.
    pub source: Option<String>,
    /// Repairs and skipped geometries, for the command to show.
    pub warnings: Vec<String>,
}

const GEOJSON_HELP: &str =
    "give GeoJSON land polygons in lon/lat (WGS84): a FeatureCollection, a Feature or a bare Polygon or MultiPolygon";

impl Land {
    /// Reads a GeoJSON file.
    pub fn load(path: &Path) -> Result<Land> {
        let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, "cannot read the land polygons", e))?;
        let stem = path
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_default();
        Land::parse(&text, &path.display().to_string(), &stem)
    }

    /// Parses GeoJSON; `source` names it in messages and `stem` titles it when the
    /// collection has no name.
    pub fn parse(text: &str, source: &str, stem: &str) -> Result<Land> {
        // serde_json first, for the line and column of a syntax error.
        let value: serde_json::Value = serde_json::from_str(text).map_err(|e| {
            ParseError::at(
                source,
                e.line(),
                e.column(),
                format!("not JSON, so not GeoJSON: {e}"),
                GEOJSON_HELP,
            )
        })?;
        let object = value.as_object().cloned();
        let geojson: geojson::GeoJson = serde_json::from_value(value)
            .map_err(|e| ParseError::file(source, format!("not GeoJSON: {e}"), GEOJSON_HELP))?;
        let text_of = |key: &str| {
            object
                .as_ref()
                .and_then(|o| o.get(key))
                .and_then(|v| v.as_str())
                .map(str::to_string)
        };
        let title = match (text_of("name"), text_of("description")) {
            (Some(n), Some(d)) => format!("{n}: {d}"),
            (Some(n), None) => n,
            (None, Some(d)) => format!("{stem}: {d}"),
            (None, None) => stem.to_string(),
        };
        let mut land = Land {
            polygons: Vec::new(),
            title,
            source: text_of("source"),
            warnings: Vec::new(),
        };
        let geometries: Vec<(String, geojson::Geometry)> = match geojson {
            geojson::GeoJson::FeatureCollection(fc) => fc
                .features
                .into_iter()
                .enumerate()
                .filter_map(|(i, f)| f.geometry.map(|g| (format!("feature {i}"), g)))
                .collect(),
            geojson::GeoJson::Feature(f) => f.geometry.map(|g| ("the feature".to_string(), g)).into_iter().collect(),
            geojson::GeoJson::Geometry(g) => vec![("the geometry".to_string(), g)],
        };
        let mut skipped = 0;
        for (what, geometry) in geometries {
            let geometry: geo::Geometry<f64> = geo::Geometry::try_from(geometry)
                .map_err(|e| ParseError::file(source, format!("{what}: {e}"), GEOJSON_HELP))?;
            land.add(geometry, &what, source, &mut skipped)?;
        }
        if skipped > 0 {
            land.warnings.push(format!(
                "{source}: ignored {skipped} geometries that are not polygons (points, lines)"
            ));
        }
        if land.polygons.is_empty() {
            return Err(
                ParseError::file(source, "the GeoJSON has no Polygon or MultiPolygon in it", GEOJSON_HELP).into(),
            );
        }
        Ok(land)
    }

    fn add(&mut self, geometry: geo::Geometry<f64>, what: &str, source: &str, skipped: &mut usize) -> Result<()> {
        match geometry {
            geo::Geometry::Polygon(p) => self.add_polygon(p, what, source),
            geo::Geometry::MultiPolygon(m) => {
                for (k, p) in m.0.into_iter().enumerate() {
                    self.add_polygon(p, &format!("{what}, polygon {k}"), source)?;
                }
                Ok(())
            }
            geo::Geometry::GeometryCollection(c) => {
                for (k, g) in c.0.into_iter().enumerate() {
                    self.add(g, &format!("{what}, geometry {k}"), source, skipped)?;
                }
                Ok(())
            }
            _ => {
                *skipped += 1;
                Ok(())
            }
        }
    }

    /// Checks the coordinates are lon/lat and repairs an invalid polygon (a self-intersecting
    /// ring, say) with `geo`'s `MakeValid`, or reports it.
    fn add_polygon(&mut self, polygon: Polygon<f64>, what: &str, source: &str) -> Result<()> {
        use geo::CoordsIter;
        if let Some(c) = polygon
            .coords_iter()
            .find(|c| !(c.x.abs() <= 180.0 && c.y.abs() <= 90.0))
        {
            return Err(ParseError::file(
                source,
                format!("{what}: the position ({}, {}) is not a longitude and latitude", c.x, c.y),
                "the coordinates must be WGS84 lon/lat in degrees (EPSG:4326); reproject, e.g. `ogr2ogr -t_srs EPSG:4326`",
            )
            .into());
        }
        if polygon.exterior().0.len() < 4 {
            self.warnings
                .push(format!("{source}: {what}: a ring of fewer than 3 points, ignored"));
            return Ok(());
        }
        if polygon.is_valid() {
            self.polygons.push(polygon);
            return Ok(());
        }
        let problem = polygon
            .validation_errors()
            .first()
            .map(|e| e.to_string())
            .unwrap_or_default();
        match polygon.make_valid() {
            Ok(repaired) => {
                self.warnings.push(format!(
                    "{source}: {what} is not a valid polygon ({problem}); repaired with geo's MakeValid"
                ));
                self.polygons.extend(repaired.0);
                Ok(())
            }
            Err(e) => Err(ParseError::file(
                source,
                format!("{what} is not a valid polygon ({problem}) and could not be repaired: {e}"),
                "fix the polygon, e.g. with `ogr2ogr -makevalid` or shapely's make_valid",
            )
            .into()),
        }
    }

    /// The polygons in the grid's metres (x east, y south, from the north-west corner).
    pub fn projected(&self, georef: &GeoRef) -> MultiPolygon<f64> {
        MultiPolygon(
            self.polygons
                .iter()
                .map(|p| {
                    p.map_coords(|c| {
                        let (x, y) = georef.to_xy(c.x, c.y);
                        coord! { x: x, y: y }
                    })
                })
                .collect(),
        )
    }
}

/// Which cells are land (row-major): a polygon intersects the closed cell, or with
/// `margin_m > 0` lies within `margin_m` of it.
pub fn rasterise(land: &Land, georef: &GeoRef, margin_m: f64) -> Vec<bool> {
    let (rows, cols) = georef.size();
    let c = georef.cell_m;
    let mut blocked = vec![false; rows * cols];
    let cell = |row: usize, col: usize| {
        Rect::new(
            coord! { x: col as f64 * c, y: row as f64 * c },
            coord! { x: (col + 1) as f64 * c, y: (row + 1) as f64 * c },
        )
    };
    for polygon in land.projected(georef).0 {
        let Some(bounds) = polygon.bounding_rect() else {
            continue;
        };
        // Only the cells that the polygon's bounding box (grown by the margin) reaches.
        let span = |lo: f64, hi: f64, n: usize| {
            let first = ((lo - margin_m) / c).floor().max(0.0) as usize;
            let last = (((hi + margin_m) / c).floor().max(-1.0) + 1.0).min(n as f64) as usize;
            first..last
        };
        for row in span(bounds.min().y, bounds.max().y, rows) {
            for col in span(bounds.min().x, bounds.max().x, cols) {
                let k = row * cols + col;
                if blocked[k] {
                    continue;
                }
                let rect = cell(row, col);
                blocked[k] = polygon.intersects(&rect)
                    || (margin_m > 0.0 && Euclidean.distance(&rect.to_polygon(), &polygon) <= margin_m);
            }
        }
    }
    blocked
}

/// A chart from land polygons, with its georeference.
pub fn chart(land: &Land, georef: GeoRef, margin_m: f64) -> Result<GridMap> {
    if !(margin_m.is_finite() && margin_m >= 0.0) {
        return Err(Error::invalid(
            format!("the margin {margin_m} m is not a distance"),
            "give --margin-m in metres, 0 or more",
        ));
    }
    let blocked = rasterise(land, &georef, margin_m);
    let (rows, cols) = georef.size();
    let mut map = GridMap::from_blocked(rows, cols, blocked, land.title.clone());
    map.georef = Some(GeoRef { margin_m, ..georef });
    Ok(map)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A bbox of 10 x 10 cells of 1 km at the equator, with a polygon given in cells.
    fn grid() -> GeoRef {
        let deg = 1000.0 / (crate::map::georef::EARTH_RADIUS_M * std::f64::consts::PI / 180.0);
        // A hair more than 10 cells, so that the floor is 10 whatever the rounding.
        GeoRef::new([0.0, -5.0001 * deg, 10.0001 * deg, 5.0001 * deg], 1000.0).unwrap()
    }

    fn geojson_of_cells(georef: &GeoRef, rings: &[&[(f64, f64)]], multi: bool) -> String {
        let ring = |r: &[(f64, f64)]| {
            let pts: Vec<String> = r
                .iter()
                .map(|&(col, row)| {
                    let (lon, lat) = georef.from_xy(col * 1000.0, row * 1000.0);
                    format!("[{lon},{lat}]")
                })
                .collect();
            format!("[{}]", pts.join(","))
        };
        let body: Vec<String> = rings.iter().map(|r| ring(r)).collect();
        if multi {
            let polys: Vec<String> = body.iter().map(|r| format!("[{r}]")).collect();
            format!(r#"{{"type":"MultiPolygon","coordinates":[{}]}}"#, polys.join(","))
        } else {
            format!(
                r#"{{"type":"Feature","properties":{{}},"geometry":{{"type":"Polygon","coordinates":[{}]}}}}"#,
                body.join(",")
            )
        }
    }

    fn rows(map: &GridMap) -> Vec<String> {
        map.to_text("").lines().map(String::from).collect()
    }

    #[test]
    fn a_square_island_blocks_the_cells_it_touches() {
        let g = grid();
        // From (2.5, 2.5) to (4.5, 4.5) in cells: it reaches into cells 2..=4 both ways.
        let text = geojson_of_cells(
            &g,
            &[&[(2.5, 2.5), (4.5, 2.5), (4.5, 4.5), (2.5, 4.5), (2.5, 2.5)]],
            false,
        );
        let land = Land::parse(&text, "island", "island").unwrap();
        let map = chart(&land, g, 0.0).unwrap();
        let r = rows(&map);
        assert_eq!(map.obstacle_count(), 9, "{r:#?}");
        for row in 2..=4 {
            assert_eq!(&r[row][2..=4], "###");
        }
    }

    #[test]
    fn a_lake_inside_an_island_is_water_and_a_multipolygon_is_all_land() {
        let g = grid();
        let outer: &[(f64, f64)] = &[(1.5, 1.5), (8.5, 1.5), (8.5, 8.5), (1.5, 8.5), (1.5, 1.5)];
        // The hole covers cells 4 and 5 whole, with a tenth of a cell to spare.
        let hole: &[(f64, f64)] = &[(3.9, 3.9), (6.1, 3.9), (6.1, 6.1), (3.9, 6.1), (3.9, 3.9)];
        let text = geojson_of_cells(&g, &[outer, hole], false);
        let map = chart(&Land::parse(&text, "lake", "lake").unwrap(), g.clone(), 0.0).unwrap();
        let r = rows(&map);
        assert_eq!(map.obstacle_count(), 64 - 4, "{r:#?}");
        assert_eq!(&r[4][3..=6], "#..#");
        assert_eq!(&r[5][3..=6], "#..#");

        let a: &[(f64, f64)] = &[(0.2, 0.2), (0.8, 0.2), (0.8, 0.8), (0.2, 0.8), (0.2, 0.2)];
        let b: &[(f64, f64)] = &[(9.2, 9.2), (9.8, 9.2), (9.8, 9.8), (9.2, 9.8), (9.2, 9.2)];
        let text = geojson_of_cells(&g, &[a, b], true);
        let map = chart(&Land::parse(&text, "multi", "multi").unwrap(), g, 0.0).unwrap();
        assert_eq!(map.obstacle_count(), 2);
        assert!(map.is_blocked((0, 0)) && map.is_blocked((9, 9)));
    }

    #[test]
    fn a_margin_blocks_the_cells_within_it() {
        let g = grid();
        let text = geojson_of_cells(
            &g,
            &[&[(4.2, 4.2), (4.8, 4.2), (4.8, 4.8), (4.2, 4.8), (4.2, 4.2)]],
            false,
        );
        let land = Land::parse(&text, "rock", "rock").unwrap();
        // The rock lies 200 m from its four side neighbours, 283 m (sqrt(2) * 200) from
        // the diagonal ones and 1200 m from the cells two away.
        let map = chart(&land, g.clone(), 300.0).unwrap();
        assert_eq!(map.obstacle_count(), 9);
        let map = chart(&land, g, 250.0).unwrap();
        assert_eq!(map.obstacle_count(), 5, "{:#?}", rows(&map));
    }

    #[test]
    fn a_self_intersecting_ring_is_repaired_not_a_panic() {
        let g = grid();
        // A bow tie over cells 1..=3, crossing itself at (2.5, 2.5).
        let text = geojson_of_cells(
            &g,
            &[&[(1.5, 1.5), (3.5, 3.5), (3.5, 1.5), (1.5, 3.5), (1.5, 1.5)]],
            false,
        );
        let land = Land::parse(&text, "bowtie", "bowtie").unwrap();
        assert!(
            land.warnings.iter().any(|w| w.contains("repaired")),
            "{:?}",
            land.warnings
        );
        let repaired = chart(&land, g.clone(), 0.0).unwrap();
        // The same land as its two triangles, given valid.
        let left: &[(f64, f64)] = &[(1.5, 1.5), (2.5, 2.5), (1.5, 3.5), (1.5, 1.5)];
        let right: &[(f64, f64)] = &[(3.5, 1.5), (3.5, 3.5), (2.5, 2.5), (3.5, 1.5)];
        let text = geojson_of_cells(&g, &[left, right], true);
        let two = Land::parse(&text, "triangles", "triangles").unwrap();
        assert!(two.warnings.is_empty(), "{:?}", two.warnings);
        let expected = chart(&two, g, 0.0).unwrap();
        assert_eq!(rows(&repaired), rows(&expected));
        assert!(repaired.is_blocked((2, 1)) && repaired.is_blocked((2, 3)) && !repaired.is_blocked((0, 0)));
    }

    #[test]
    fn bad_geojson_says_what_and_where() {
        let e = Land::parse(
            "{\"type\": \"FeatureCollection\",\n \"features\": [}",
            "bad.geojson",
            "bad",
        )
        .unwrap_err();
        assert!(e.to_string().contains("bad.geojson:2:"), "{e}");
        let e = Land::parse(r#"{"type":"Point","coordinates":[1,2]}"#, "p.geojson", "p").unwrap_err();
        assert!(e.to_string().contains("no Polygon"), "{e}");
        let e = Land::parse(r#"{"type":"Nope"}"#, "n.geojson", "n").unwrap_err();
        assert!(e.to_string().contains("not GeoJSON"), "{e}");
        let e = Land::parse(
            r#"{"type":"Polygon","coordinates":[[[1000,2000],[3000,2000],[3000,4000],[1000,2000]]]}"#,
            "m.geojson",
            "m",
        )
        .unwrap_err();
        assert!(e.to_string().contains("not a longitude and latitude"), "{e}");
    }
}
