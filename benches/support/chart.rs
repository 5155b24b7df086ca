//! Line charts as SVG files next to the JSON results, like the paper's figures.

use std::path::PathBuf;

use plotters::prelude::*;

/// One line of a chart.
pub struct Series {
    /// Its legend.
    pub label: String,
    /// Its points (x, y).
    pub points: Vec<(f64, f64)>,
}

/// Writes `target/bench/<name>.svg`: the series against `x_label` and `y_label`.
pub fn line_chart(
    name: &str,
    title: &str,
    x_label: &str,
    y_label: &str,
    series: &[Series],
) -> PathBuf {
    let path = crate::support::bench_dir().join(format!("{name}.svg"));
    let (x_max, y_max) = series
        .iter()
        .flat_map(|s| s.points.iter())
        .fold((1e-9_f64, 1e-9_f64), |(x, y), p| (x.max(p.0), y.max(p.1)));
    let colors = [RED, BLUE, GREEN, MAGENTA, BLACK, CYAN];
    let drawn = (|| -> Result<(), Box<dyn std::error::Error>> {
        let root = SVGBackend::new(&path, (900, 500)).into_drawing_area();
        root.fill(&WHITE)?;
        let mut chart = ChartBuilder::on(&root)
            .caption(title, ("sans-serif", 20))
            .margin(12)
            .x_label_area_size(40)
            .y_label_area_size(60)
            .build_cartesian_2d(0.0..x_max, 0.0..y_max * 1.1)?;
        chart
            .configure_mesh()
            .x_desc(x_label)
            .y_desc(y_label)
            .draw()?;
        for (line, color) in series.iter().zip(colors.iter().cycle()) {
            chart
                .draw_series(LineSeries::new(line.points.iter().copied(), color))?
                .label(line.label.clone())
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], color));
        }
        chart
            .configure_series_labels()
            .border_style(BLACK)
            .background_style(WHITE.mix(0.8))
            .draw()?;
        root.present()?;
        Ok(())
    })();
    if let Err(error) = drawn {
        eprintln!("chart {name} not drawn: {error}");
    } else {
        println!("chart written to {}", path.display());
    }
    path
}
