//! Text that fits its figure (issue #30): titles measured with the font they are drawn in
//! (DejaVu Sans, embedded) and wrapped at spaces, legends laid out in rows, and a legend's
//! corner chosen where the data are not.

use std::sync::Once;

use plotters::prelude::*;

static FONT: &[u8] = include_bytes!("../../../../assets/fonts/DejaVuSans.ttf");
static REGISTER: Once = Once::new();

/// Registers the embedded DejaVu Sans as plotters' "sans-serif", once, so that figures need
/// no system fonts and text is measured with the font it is drawn in.
pub(super) fn register_font() {
    REGISTER.call_once(|| {
        let _ = plotters::style::register_font("sans-serif", FontStyle::Normal, FONT);
    });
}

/// The width in pixels of `text` at `size` in the figures' font.
pub fn text_width(text: &str, size: f64) -> u32 {
    register_font();
    ("sans-serif", size).into_font().box_size(text).map_or(0, |(w, _)| w)
}

/// `text` (its own lines kept) wrapped at spaces into lines of at most `width` pixels at
/// `size`. A single word wider than that is cut and ends with an ellipsis.
pub fn wrap(text: &str, size: f64, width: u32) -> Vec<String> {
    let mut out = Vec::new();
    for paragraph in text.lines() {
        let mut line = String::new();
        for word in paragraph.split(' ').filter(|w| !w.is_empty()) {
            let candidate = if line.is_empty() {
                word.to_string()
            } else {
                format!("{line} {word}")
            };
            if line.is_empty() || text_width(&candidate, size) <= width {
                line = candidate;
            } else {
                out.push(std::mem::replace(&mut line, word.to_string()));
            }
        }
        out.push(line);
    }
    for line in &mut out {
        if text_width(line, size) > width {
            while line.chars().count() > 1 && text_width(&format!("{line}…"), size) > width {
                line.pop();
            }
            line.push('…');
        }
    }
    out
}

/// Legend items in rows that fit `width` pixels from `x0`: each item's `(x, row)`. An item
/// is a 22-pixel swatch, a gap and its label at `size`.
pub fn legend_rows(labels: &[&str], size: f64, x0: i32, width: u32) -> Vec<(i32, i32)> {
    let right = x0 + width as i32;
    let (mut x, mut row) = (x0, 0);
    labels
        .iter()
        .map(|label| {
            let w = 28 + text_width(label, size) as i32 + 18;
            if x > x0 && x + w - 18 > right {
                (x, row) = (x0, row + 1);
            }
            let at = (x, row);
            x += w;
            at
        })
        .collect()
}

/// Where a legend of `box_frac` (its width and height as fractions of the plot area) hides
/// the fewest data points, each point given as `(x, y)` in `[0, 1]` of the plot area (y up).
/// Ties keep plotters' usual lower right.
pub fn emptiest_corner(points: impl Iterator<Item = (f64, f64)> + Clone, box_frac: (f64, f64)) -> SeriesLabelPosition {
    let (bw, bh) = box_frac;
    let corners = [
        (SeriesLabelPosition::LowerRight, 1.0 - bw, 0.0),
        (SeriesLabelPosition::UpperRight, 1.0 - bw, 1.0 - bh),
        (SeriesLabelPosition::UpperLeft, 0.0, 1.0 - bh),
        (SeriesLabelPosition::LowerLeft, 0.0, 0.0),
    ];
    let hidden = |x0: f64, y0: f64| {
        points
            .clone()
            .filter(|&(x, y)| x >= x0 && x <= x0 + bw && y >= y0 && y <= y0 + bh)
            .count()
    };
    let mut best = (usize::MAX, SeriesLabelPosition::LowerRight);
    for (position, x0, y0) in corners {
        let n = hidden(x0, y0);
        if n < best.0 {
            best = (n, position);
        }
    }
    best.1
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The longest titles the project writes fit their figures once wrapped: every line is
    /// measured against the width it is drawn in.
    #[test]
    fn the_longest_titles_fit_their_figures_once_wrapped() {
        let curve = "mountaincar: IPD3QN, agent.target_update.tau swept; greedy policy every 20 episodes, \
                     mean over 3 seeds, no band (fewer than 5 seeds)";
        let los = "LOS guidance (kp 1.5, kd 25.7 s, lookahead 2000 m, acceptance 600 m, clearance 500 m) on \
                   maps/coast/trondheimsfjord-500m.txt\ngoal not reached (collision); shortest 72104 m";
        let model = "model runs/a-rather-long-directory-name/and-a-subdirectory/model.safetensors";
        for (title, size, width) in [
            (curve, 22.0, 976),
            (los, 17.0, 560),
            (model, 17.0, 560),
            (los, 17.0, 200),
        ] {
            let lines = wrap(title, size, width);
            assert!(lines.len() >= 2, "{title} wraps at {width} px: {lines:?}");
            for line in &lines {
                assert!(
                    text_width(line, size) <= width,
                    "{line:?} is {} px, over {width}",
                    text_width(line, size)
                );
            }
            // Nothing is lost but spaces (and a cut word's tail, marked).
            let joined: String = lines.concat().chars().filter(|c| !c.is_whitespace()).collect();
            let original: String = title.chars().filter(|c| !c.is_whitespace()).collect();
            assert!(joined == original || joined.contains('…'), "{lines:?}");
        }
        // A title that fits stays one line.
        assert_eq!(wrap("maze: the algorithms", 22.0, 976), ["maze: the algorithms"]);
        // A word wider than the figure is cut, with an ellipsis, to fit.
        let cut = wrap(model, 17.0, 120);
        assert!(
            cut.iter().all(|l| text_width(l, 17.0) <= 120) && cut.iter().any(|l| l.ends_with('…')),
            "{cut:?}"
        );
    }

    #[test]
    fn legends_wrap_into_rows_that_fit() {
        let labels = [
            "track",
            "any-angle shortest path",
            "least-time route",
            "current",
            "start",
            "goal",
        ];
        let rows = legend_rows(&labels, 14.0, 20, 300);
        assert!(rows.iter().map(|r| r.1).max().unwrap() >= 2, "{rows:?}");
        for (k, &(x, _)) in rows.iter().enumerate() {
            assert!(
                x + 28 + text_width(labels[k], 14.0) as i32 <= 320 || x == 20,
                "{k}: {rows:?}"
            );
        }
        assert_eq!(
            legend_rows(&labels[..2], 14.0, 20, 2000).iter().map(|r| r.1).max(),
            Some(0)
        );
    }

    #[test]
    fn the_legend_goes_where_the_data_are_not() {
        // Data along the bottom right (a falling curve ending low): the legend goes up.
        let falling = (0..100).map(|i| (i as f64 / 99.0, 1.0 - i as f64 / 99.0));
        assert!(matches!(
            emptiest_corner(falling, (0.2, 0.3)),
            SeriesLabelPosition::UpperRight | SeriesLabelPosition::LowerLeft
        ));
        let rising = (0..100).map(|i| (i as f64 / 99.0, i as f64 / 99.0));
        assert!(matches!(
            emptiest_corner(rising, (0.2, 0.3)),
            SeriesLabelPosition::LowerRight | SeriesLabelPosition::UpperLeft
        ));
        // A curve along the top: the lower right, as before.
        let top = (0..100).map(|i| (i as f64 / 99.0, 0.95));
        assert!(matches!(
            emptiest_corner(top, (0.2, 0.3)),
            SeriesLabelPosition::LowerRight
        ));
        // Data everywhere but the upper left.
        let most = (0..400)
            .map(|i| ((i % 20) as f64 / 19.0, (i / 20) as f64 / 19.0))
            .filter(|&(x, y)| x > 0.3 || y < 0.6);
        assert!(matches!(
            emptiest_corner(most, (0.2, 0.3)),
            SeriesLabelPosition::UpperLeft
        ));
    }
}
