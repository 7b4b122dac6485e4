//! The plain-data description of a figure: what the caller fills in.

/// How a line is stroked. The paper draws the desired trajectory red dotted,
/// NTSMC blue solid and the TS-NTSMC variants green dash-dot and magenta dashed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
#[non_exhaustive]
pub enum LineStyle {
    /// Continuous line.
    #[default]
    Solid,
    /// Long dashes.
    Dashed,
    /// Dots.
    Dotted,
    /// Alternating dash and dot.
    DashDot,
}

impl LineStyle {
    /// On/off lengths in units of the line width (empty for solid).
    pub(crate) fn pattern(self) -> &'static [f64] {
        match self {
            Self::Solid => &[],
            Self::Dashed => &[5.0, 3.0],
            Self::Dotted => &[1.0, 2.0],
            Self::DashDot => &[5.0, 2.0, 1.0, 2.0],
        }
    }
}

/// An sRGB colour.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct Color(pub u8, pub u8, pub u8);

impl Color {
    /// Black.
    pub const BLACK: Self = Self(0, 0, 0);
    /// Red (the paper's desired trajectory).
    pub const RED: Self = Self(220, 20, 20);
    /// Blue (the paper's NTSMC).
    pub const BLUE: Self = Self(20, 60, 220);
    /// Green (the paper's TS-NTSMC, dash-dot).
    pub const GREEN: Self = Self(0, 150, 0);
    /// Magenta (the paper's TS-NTSMC, dashed).
    pub const MAGENTA: Self = Self(200, 0, 200);
    /// Mid grey.
    pub const GRAY: Self = Self(110, 110, 110);

    /// The default palette, used in order for items without a colour
    /// (the "tab10" colours).
    pub const PALETTE: [Self; 10] = [
        Self(31, 119, 180),
        Self(255, 127, 14),
        Self(44, 160, 44),
        Self(214, 39, 40),
        Self(148, 103, 189),
        Self(140, 86, 75),
        Self(227, 119, 194),
        Self(127, 127, 127),
        Self(188, 189, 34),
        Self(23, 190, 207),
    ];

    /// The `i`-th palette colour, cycling.
    pub fn palette(i: usize) -> Self {
        Self::PALETTE[i % Self::PALETTE.len()]
    }
}

/// One line: `y` against `x`, same length. Non-finite values leave gaps.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Series {
    /// Legend text; an empty label keeps the series out of the legend.
    pub label: String,
    /// Abscissae.
    pub x: Vec<f64>,
    /// Ordinates.
    pub y: Vec<f64>,
    /// Stroke pattern.
    pub style: LineStyle,
    /// Colour; `None` takes the next palette colour of the panel.
    pub color: Option<Color>,
}

impl Series {
    /// A solid series with a palette colour.
    pub fn new(label: impl Into<String>, x: Vec<f64>, y: Vec<f64>) -> Self {
        Self {
            label: label.into(),
            x,
            y,
            style: LineStyle::Solid,
            color: None,
        }
    }
    /// Set the stroke pattern.
    #[must_use]
    pub fn style(mut self, style: LineStyle) -> Self {
        self.style = style;
        self
    }
    /// Solid stroke.
    #[must_use]
    pub fn solid(self) -> Self {
        self.style(LineStyle::Solid)
    }
    /// Dashed stroke.
    #[must_use]
    pub fn dashed(self) -> Self {
        self.style(LineStyle::Dashed)
    }
    /// Dotted stroke.
    #[must_use]
    pub fn dotted(self) -> Self {
        self.style(LineStyle::Dotted)
    }
    /// Dash-dot stroke.
    #[must_use]
    pub fn dash_dot(self) -> Self {
        self.style(LineStyle::DashDot)
    }
    /// Fix the colour.
    #[must_use]
    pub fn color(mut self, color: Color) -> Self {
        self.color = Some(color);
        self
    }
}

/// A filled translucent area between `lo` and `hi` over `x`
/// (e.g. a p5–p95 envelope of Monte Carlo runs).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Band {
    /// Legend text; empty keeps the band out of the legend.
    pub label: String,
    /// Abscissae, ideally increasing.
    pub x: Vec<f64>,
    /// Lower edge, same length as `x`.
    pub lo: Vec<f64>,
    /// Upper edge, same length as `x`.
    pub hi: Vec<f64>,
    /// Colour; `None` takes the next palette colour of the panel.
    pub color: Option<Color>,
}

impl Band {
    /// A band with a palette colour.
    pub fn new(label: impl Into<String>, x: Vec<f64>, lo: Vec<f64>, hi: Vec<f64>) -> Self {
        Self {
            label: label.into(),
            x,
            lo,
            hi,
            color: None,
        }
    }
    /// Fix the colour.
    #[must_use]
    pub fn color(mut self, color: Color) -> Self {
        self.color = Some(color);
        self
    }
}

/// Unconnected markers.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Scatter {
    /// Legend text; empty keeps the markers out of the legend.
    pub label: String,
    /// Abscissae.
    pub x: Vec<f64>,
    /// Ordinates, same length as `x`.
    pub y: Vec<f64>,
    /// Colour; `None` takes the next palette colour of the panel.
    pub color: Option<Color>,
}

impl Scatter {
    /// Markers with a palette colour.
    pub fn new(label: impl Into<String>, x: Vec<f64>, y: Vec<f64>) -> Self {
        Self {
            label: label.into(),
            x,
            y,
            color: None,
        }
    }
    /// Fix the colour.
    #[must_use]
    pub fn color(mut self, color: Color) -> Self {
        self.color = Some(color);
        self
    }
}

/// One chart: axes, mesh, legend and the items drawn on it.
///
/// Palette colours are handed out in the order series, bands, scatters.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Panel {
    /// Title above the chart.
    pub title: String,
    /// x-axis label, with its unit, e.g. `"t (s)"`.
    pub x_label: String,
    /// y-axis label, with its unit, e.g. `"e_x (m)"`.
    pub y_label: String,
    /// Lines.
    pub series: Vec<Series>,
    /// Fixed x range; `None` fits the data with a small margin. When only
    /// the x range is fixed, the auto y range fits the data inside it.
    pub x_range: Option<(f64, f64)>,
    /// Fixed y range; `None` fits the data with a small margin.
    pub y_range: Option<(f64, f64)>,
    /// Keep one data unit the same length on both axes (x–y trajectories);
    /// ranges are widened as needed.
    pub equal_aspect: bool,
    /// Filled envelopes, drawn under everything else.
    pub bands: Vec<Band>,
    /// Markers, drawn on top of the lines.
    pub points: Vec<Scatter>,
}

impl Panel {
    /// An empty panel.
    pub fn new(
        title: impl Into<String>,
        x_label: impl Into<String>,
        y_label: impl Into<String>,
    ) -> Self {
        Self {
            title: title.into(),
            x_label: x_label.into(),
            y_label: y_label.into(),
            ..Self::default()
        }
    }
    /// Add a line.
    #[must_use]
    pub fn with_series(mut self, s: Series) -> Self {
        self.series.push(s);
        self
    }
    /// Add a band.
    #[must_use]
    pub fn with_band(mut self, b: Band) -> Self {
        self.bands.push(b);
        self
    }
    /// Add markers.
    #[must_use]
    pub fn with_points(mut self, p: Scatter) -> Self {
        self.points.push(p);
        self
    }
    /// Fix the x range.
    #[must_use]
    pub fn x_range(mut self, lo: f64, hi: f64) -> Self {
        self.x_range = Some((lo, hi));
        self
    }
    /// Fix the y range.
    #[must_use]
    pub fn y_range(mut self, lo: f64, hi: f64) -> Self {
        self.y_range = Some((lo, hi));
        self
    }
    /// Equal x and y scales.
    #[must_use]
    pub fn equal_aspect(mut self) -> Self {
        self.equal_aspect = true;
        self
    }
}

/// Panels in a grid under an optional title, rendered at a fixed pixel size
/// (the SVG uses the same size in user units).
#[derive(Debug, Clone, PartialEq)]
pub struct Figure {
    /// Title above all panels; empty for none.
    pub title: String,
    /// Panels, filled row by row.
    pub panels: Vec<Panel>,
    /// Grid columns; `0` is treated as `1` and more columns than panels as
    /// one row. Rows follow from the panel count.
    pub columns: usize,
    /// Image width in pixels.
    pub width_px: u32,
    /// Image height in pixels.
    pub height_px: u32,
}

impl Default for Figure {
    fn default() -> Self {
        Self {
            title: String::new(),
            panels: Vec::new(),
            columns: 1,
            width_px: 1200,
            height_px: 800,
        }
    }
}

impl Figure {
    /// An empty figure of the given size and grid width.
    pub fn new(title: impl Into<String>, columns: usize, width_px: u32, height_px: u32) -> Self {
        Self {
            title: title.into(),
            panels: Vec::new(),
            columns,
            width_px,
            height_px,
        }
    }
    /// Add a panel.
    #[must_use]
    pub fn with_panel(mut self, p: Panel) -> Self {
        self.panels.push(p);
        self
    }
}

/// Translucent overlaid histogram bars, one colour per group, with a legend.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Histogram {
    /// Chart title.
    pub title: String,
    /// x-axis label with unit.
    pub x_label: String,
    /// y-axis label, e.g. `"runs"`.
    pub y_label: String,
    /// `(legend label, values)`; non-finite values are skipped.
    pub groups: Vec<(String, Vec<f64>)>,
    /// Each group's weights, as long as its values (empty: each value
    /// counts once); for a histogram drawn from a summary of the data
    /// rather than the data.
    pub weights: Vec<Vec<f64>>,
    /// Number of equal bins over the range (shared by all groups), >= 1.
    pub bins: usize,
    /// Bin range; `None` spans the finite values of all groups.
    /// Values outside a fixed range are not counted.
    pub range: Option<(f64, f64)>,
}

impl Histogram {
    /// An empty histogram.
    pub fn new(
        title: impl Into<String>,
        x_label: impl Into<String>,
        y_label: impl Into<String>,
        bins: usize,
    ) -> Self {
        Self {
            title: title.into(),
            x_label: x_label.into(),
            y_label: y_label.into(),
            groups: Vec::new(),
            weights: Vec::new(),
            bins,
            range: None,
        }
    }
    /// Add a group.
    #[must_use]
    pub fn with_group(mut self, label: impl Into<String>, values: Vec<f64>) -> Self {
        self.groups.push((label.into(), values));
        self.weights.push(Vec::new());
        self
    }
    /// Add a group of weighted values (`weights[i]` counts for
    /// `values[i]`; a length mismatch counts each value once).
    #[must_use]
    pub fn with_weighted_group(
        mut self,
        label: impl Into<String>,
        values: Vec<f64>,
        weights: Vec<f64>,
    ) -> Self {
        let weights = if weights.len() == values.len() {
            weights
        } else {
            Vec::new()
        };
        self.groups.push((label.into(), values));
        self.weights.push(weights);
        self
    }
    /// Fix the bin range.
    #[must_use]
    pub fn range(mut self, lo: f64, hi: f64) -> Self {
        self.range = Some((lo, hi));
        self
    }
}
