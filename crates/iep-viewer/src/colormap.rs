//! Colour maps for per-vertex quantities, and their legends.

/// Eight well-separated colours for categories (Tableau 10, less grey and olive).
const CATEGORIES: [[f32; 3]; 8] = [
    [0.122, 0.467, 0.706],
    [1.000, 0.498, 0.055],
    [0.173, 0.627, 0.173],
    [0.839, 0.153, 0.157],
    [0.580, 0.404, 0.741],
    [0.549, 0.337, 0.294],
    [0.890, 0.467, 0.761],
    [0.090, 0.745, 0.812],
];

/// The colour of meshes without a colour map.
pub const PLAIN: [f32; 3] = [0.80, 0.70, 0.62];
/// Vertices outside every category (e.g. outside all patches).
pub const BACKGROUND: [f32; 3] = [0.72, 0.72, 0.72];
/// Marked vertices (the top-ranked seeds).
pub const MARK: [f32; 3] = [0.95, 0.10, 0.10];

/// Viridis at `t` in `[0, 1]` (clamped; NaN is the low end), from `colorous` (d3's port of
/// matplotlib's map), as sRGB in `[0, 1]`.
///
/// ```
/// use iep_viewer::colormap::viridis;
/// let dark = viridis(0.0);
/// assert!((dark[0] - 0.267).abs() < 0.005 && (dark[2] - 0.329).abs() < 0.005);
/// assert_eq!(viridis(2.0), viridis(1.0));
/// assert!(viridis(0.5)[1] > viridis(0.0)[1]);
/// ```
pub fn viridis(t: f32) -> [f32; 3] {
    let t = if t.is_nan() { 0.0 } else { t.clamp(0.0, 1.0) };
    let c = colorous::VIRIDIS.eval_continuous(f64::from(t));
    [c.r, c.g, c.b].map(|v| f32::from(v) / 255.0)
}

/// The colour of category `i` (cycling).
pub fn category(i: usize) -> [f32; 3] {
    CATEGORIES[i % CATEGORIES.len()]
}

/// What a colour map's legend shows.
#[derive(Debug, Clone, PartialEq)]
pub enum Legend {
    /// A continuous scale from `min` to `max` (viridis).
    Scale {
        /// What is shown, with its unit.
        title: String,
        /// The value at the low end.
        min: f32,
        /// The value at the high end.
        max: f32,
    },
    /// Named colours.
    Categories {
        /// What is shown.
        title: String,
        /// Each entry's name and colour.
        entries: Vec<(String, [f32; 3])>,
    },
}

/// Colours `values` on viridis from their minimum to their maximum; returns the colours and
/// the legend.
///
/// ```
/// use iep_viewer::colormap::{scale, viridis, Legend};
/// let (colours, legend) = scale(&[1.0, 3.0, 2.0], "x");
/// assert_eq!(colours[0], viridis(0.0));
/// assert_eq!(colours[1], viridis(1.0));
/// assert_eq!(legend, Legend::Scale { title: "x".into(), min: 1.0, max: 3.0 });
/// ```
pub fn scale(values: &[f32], title: &str) -> (Vec<[f32; 3]>, Legend) {
    let finite = values.iter().copied().filter(|v| v.is_finite());
    let (min, max) = finite.fold((f32::INFINITY, f32::NEG_INFINITY), |(lo, hi), v| {
        (lo.min(v), hi.max(v))
    });
    let (min, max) = if min <= max { (min, max) } else { (0.0, 0.0) };
    let span = if max > min { max - min } else { 1.0 };
    let colours = values.iter().map(|v| viridis((v - min) / span)).collect();
    let legend = Legend::Scale {
        title: title.to_string(),
        min,
        max,
    };
    (colours, legend)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Published values of matplotlib's viridis (`matplotlib.colormaps["viridis"](t)`), at
    /// interior points.
    #[test]
    fn viridis_matches_matplotlib_between_its_samples() {
        let published = [
            (0.05, [0.280267, 0.073417, 0.397163]),
            (0.45, [0.144759, 0.519093, 0.556572]),
            (0.85, [0.606045, 0.850733, 0.236712]),
            (0.95, [0.876168, 0.891125, 0.09525]),
        ];
        for (t, expected) in published {
            let got = viridis(t);
            for c in 0..3 {
                assert!(
                    (got[c] - expected[c]).abs() < 0.03,
                    "t = {t}: {got:?} against {expected:?}"
                );
            }
        }
        let eight = viridis(0.8);
        for (got, expected) in eight.iter().zip([0.477504, 0.821444, 0.318195]) {
            assert!((got - expected).abs() < 0.01, "{eight:?}");
        }
    }
}
