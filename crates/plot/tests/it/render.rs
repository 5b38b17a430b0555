//! Rendering, determinism, degenerate data and atomic writes.

use std::fs;
use std::path::Path;

use ppc_plot::{Figure, Panel, PlotError, Series, Style, output_paths, render};

fn sine_figure(n: usize) -> Figure {
    let t: Vec<f64> = (0..n).map(|k| k as f64 * 0.01).collect();
    let q: Vec<f64> = t.iter().map(|t| t.sin()).collect();
    let r: Vec<f64> = t.iter().map(|t| (t - 0.2).sin()).collect();
    let b: Vec<f64> = t.iter().map(|t| 0.5 + (-t).exp()).collect();
    let mb: Vec<f64> = b.iter().map(|v| -v).collect();
    Figure::new("Joint tracking test")
        .with(
            Panel::new("Joint 1", "t [s]", "q₁ [rad]")
                .with(Series::new("q₁ actual", t.clone(), q, Style::Solid(0)))
                .with(Series::new("q₁ reference", t.clone(), r, Style::Dashed(1))),
        )
        .with(
            Panel::new("Funnel", "t [s]", "e [rad]")
                .with(Series::new("±λ₁₁ & <bound>", t.clone(), b, Style::Bound))
                .with(Series::new("", t, mb, Style::Bound)),
        )
}

/// (width, height) from the IHDR chunk of a PNG.
fn png_size(bytes: &[u8]) -> (u32, u32) {
    assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n", "PNG signature");
    assert_eq!(&bytes[12..16], b"IHDR");
    let w = u32::from_be_bytes(bytes[16..20].try_into().unwrap());
    let h = u32::from_be_bytes(bytes[20..24].try_into().unwrap());
    (w, h)
}

/// The trimmed contents of the `<text>` elements of an SVG document.
fn svg_texts(svg: &str) -> Vec<String> {
    svg.split("<text")
        .skip(1)
        .filter_map(|t| {
            let body = &t[t.find('>')? + 1..];
            Some(body[..body.find("</text>")?].trim().to_string())
        })
        .collect()
}

fn names_in(dir: &Path) -> Vec<String> {
    let mut names: Vec<String> = fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    names
}

#[test]
fn renders_png_and_svg() {
    let dir = tempfile::tempdir().unwrap();
    let figure = sine_figure(500);
    let stem = dir.path().join("fig");
    render(&figure, &stem).unwrap();
    let (png, svg) = output_paths(&stem);
    assert_eq!(png, dir.path().join("fig.png"));
    assert_eq!(svg, dir.path().join("fig.svg"));

    let bytes = fs::read(&png).unwrap();
    assert_eq!(png_size(&bytes), figure.pixel_size());
    assert_eq!(figure.pixel_size(), (1000, 44 + 2 * 320));
    assert!(bytes.ends_with(&[0xAE, 0x42, 0x60, 0x82]), "IEND chunk");

    let text = fs::read_to_string(&svg).unwrap();
    assert!(text.starts_with("<svg"), "{}", &text[..50]);
    assert!(text.trim_end().ends_with("</svg>"));
    assert_eq!(
        text.matches("<text").count(),
        text.matches("</text>").count()
    );
    let texts = svg_texts(&text);
    for needle in [
        "Joint tracking test",
        "q₁ actual",
        "q₁ reference",
        "±λ₁₁ &amp; &lt;bound&gt;",
        "t [s]",
        "q₁ [rad]",
        "Joint 1",
    ] {
        assert!(
            texts.iter().any(|t| t == needle),
            "SVG lacks text {needle:?}"
        );
    }
    // The unlabelled series is not in the legend (only the one bound entry).
    assert_eq!(texts.iter().filter(|t| t.contains("λ₁₁")).count(), 1);
    assert_eq!(names_in(dir.path()), ["fig.png", "fig.svg"]);
}

#[test]
fn rendering_is_deterministic() {
    let a = tempfile::tempdir().unwrap();
    let b = tempfile::tempdir().unwrap();
    let figure = sine_figure(6000); // also exercises decimation
    render(&figure, &a.path().join("f")).unwrap();
    render(&figure, &b.path().join("f")).unwrap();
    for name in ["f.png", "f.svg"] {
        let x = fs::read(a.path().join(name)).unwrap();
        let y = fs::read(b.path().join(name)).unwrap();
        assert!(x == y, "{name} differs between two renders");
    }
    // Rendering over an existing file replaces it with identical bytes.
    render(&figure, &a.path().join("f")).unwrap();
    assert_eq!(
        fs::read(a.path().join("f.png")).unwrap(),
        fs::read(b.path().join("f.png")).unwrap()
    );
}

#[test]
fn degenerate_data_renders() {
    let dir = tempfile::tempdir().unwrap();
    let x: Vec<f64> = (0..50).map(f64::from).collect();
    let mut noisy: Vec<f64> = x.iter().map(|v| v.sin()).collect();
    noisy[3] = f64::NAN;
    noisy[10] = f64::INFINITY;
    noisy[11] = f64::NEG_INFINITY;
    noisy[20] = 1e308;
    noisy[30] = f64::NAN;
    noisy[32] = f64::NAN; // leaves an isolated point at 31
    let mut xs = x.clone();
    xs[40] = f64::NAN;
    let figure = Figure::new("Degenerate")
        .with(
            Panel::new("NaN and inf", "x [-]", "y [-]").with(Series::new(
                "noisy",
                xs,
                noisy,
                Style::Solid(2),
            )),
        )
        .with(Panel::new("constant zero", "x", "y").with(Series::new(
            "zero",
            x.clone(),
            vec![0.0; 50],
            Style::Solid(0),
        )))
        .with(
            Panel::new("constant 5 and a single point", "x", "y")
                .with(Series::new(
                    "five",
                    x.clone(),
                    vec![5.0; 50],
                    Style::Dashed(1),
                ))
                .with(Series::new(
                    "one point",
                    vec![3.0],
                    vec![5.0],
                    Style::Solid(3),
                )),
        )
        .with(Panel::new("all NaN", "x", "y").with(Series::new(
            "nan",
            x.clone(),
            vec![f64::NAN; 50],
            Style::Solid(0),
        )))
        .with(
            Panel::new("empty series and no series", "x", "y").with(Series::new(
                "empty",
                vec![],
                vec![],
                Style::Bound,
            )),
        )
        .with(Panel::new("", "", ""))
        .with(Panel::new("tiny values", "x", "y").with(Series::new(
            "tiny",
            x.clone(),
            x.iter().map(|v| 1e-9 * v).collect(),
            Style::Solid(0),
        )))
        .with(Panel::new("huge values", "x", "y").with(Series::new(
            "huge",
            x.clone(),
            x.iter().map(|v| 1e12 + 1e9 * v).collect(),
            Style::Solid(0),
        )));
    let stem = dir.path().join("degenerate");
    render(&figure, &stem).unwrap();
    let (png, svg) = output_paths(&stem);
    if let Some(keep) = std::env::var_os("PPC_PLOT_KEEP") {
        // For a visual check of the output.
        fs::copy(&png, Path::new(&keep).join("degenerate.png")).unwrap();
    }
    assert_eq!(png_size(&fs::read(png).unwrap()), figure.pixel_size());
    assert!(fs::read_to_string(svg).unwrap().contains("no data"));

    // No panels at all, and no title.
    let empty = Figure::default();
    render(&empty, &dir.path().join("empty")).unwrap();
    assert!(dir.path().join("empty.png").exists());
}

#[test]
fn long_series_render() {
    let dir = tempfile::tempdir().unwrap();
    let n = 100_000;
    let t: Vec<f64> = (0..n).map(|k| k as f64 * 1e-4).collect();
    let mut y: Vec<f64> = t.iter().map(|t| (50.0 * t).sin()).collect();
    y[54_321] = 25.0; // a one-sample spike must survive decimation
    let figure = Figure::new("Long").with(
        Panel::new("100k points", "t [s]", "y [-]").with(Series::new("y", t, y, Style::Solid(0))),
    );
    render(&figure, &dir.path().join("long")).unwrap();
    let svg = fs::read_to_string(dir.path().join("long.svg")).unwrap();
    assert!(
        svg.len() < 2_000_000,
        "decimated SVG is {} bytes",
        svg.len()
    );
    // The y axis reaches the spike: a tick label of 20 exists.
    assert!(svg_texts(&svg).iter().any(|t| t == "20"), "no tick at 20");
    // And the decimated line still goes up to it: the highest point of the
    // data polyline (palette colour 0) is in the upper part of the panel,
    // far above the ±1 sine (the panel spans y = 44..364 px).
    let top = svg
        .split("<polyline")
        .filter(|p| p.contains("stroke=\"#0072B2\""))
        .flat_map(|p| {
            let pts = p.split("points=\"").nth(1).unwrap_or("");
            let pts = &pts[..pts.find('"').unwrap_or(0)];
            let ys: Vec<i32> = pts
                .split_whitespace()
                .filter_map(|xy| xy.split_once(',').and_then(|(_, y)| y.parse().ok()))
                .collect();
            // Skip the two-point legend sample.
            if ys.len() > 2 { ys } else { Vec::new() }
        })
        .min()
        .expect("data polyline");
    assert!(
        top < 120,
        "spike lost by decimation: highest point at y = {top} px"
    );
}

#[test]
fn length_mismatch_is_an_error() {
    let dir = tempfile::tempdir().unwrap();
    let figure = Figure::new("bad").with(Panel::new("p", "x", "y").with(Series::new(
        "short",
        vec![0.0, 1.0, 2.0],
        vec![0.0, 1.0],
        Style::Solid(0),
    )));
    let err = render(&figure, &dir.path().join("bad")).unwrap_err();
    assert!(matches!(err, PlotError::Invalid(_)), "{err:?}");
    let msg = err.to_string();
    assert!(
        msg.contains("short") && msg.contains('3') && msg.contains('2'),
        "{msg}"
    );
    assert!(names_in(dir.path()).is_empty());
}

#[test]
fn missing_directory_fails_and_leaves_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let stem = dir.path().join("no_such_dir").join("fig");
    let err = render(&sine_figure(100), &stem).unwrap_err();
    assert!(matches!(err, PlotError::Io { .. }), "{err:?}");
    assert!(err.to_string().contains("no_such_dir"), "{err}");
    assert!(names_in(dir.path()).is_empty());
}

#[test]
fn failed_rename_removes_the_temporary_file() {
    let dir = tempfile::tempdir().unwrap();
    // A non-empty directory where the PNG should go: the final rename fails.
    fs::create_dir(dir.path().join("fig.png")).unwrap();
    fs::write(dir.path().join("fig.png").join("keep"), b"x").unwrap();
    let err = render(&sine_figure(100), &dir.path().join("fig")).unwrap_err();
    assert!(matches!(err, PlotError::Io { .. }), "{err:?}");
    assert!(err.to_string().contains("fig.png"), "{err}");
    // The SVG was completed before; no temporary file remains.
    assert_eq!(names_in(dir.path()), ["fig.png", "fig.svg"]);
    assert_eq!(names_in(&dir.path().join("fig.png")), ["keep"]);
}

#[test]
fn stem_without_file_name_is_an_error() {
    let err = render(&sine_figure(10), Path::new("/")).unwrap_err();
    assert!(matches!(err, PlotError::Invalid(_)), "{err:?}");
}

fn heat_figure() -> Figure {
    let map = ppc_plot::HeatMap {
        columns: vec!["0".into(), "10".into(), "50".into()],
        rows: vec!["0 ms".into(), "5 ms".into()],
        values: vec![vec![1.0, 0.5, f64::NAN], vec![0.0, 1.0, 0.25]],
        text: vec![
            vec!["3/3".into(), "2/4".into(), "".into()],
            vec!["0/3".into(), "3/3".into(), "1/4".into()],
        ],
        range: (0.0, 1.0),
    };
    Figure::new("Heat").with(Panel::heatmap("kept", "loss [%]", "jitter", map))
}

#[test]
fn heat_maps_print_every_cell_and_label_and_render_deterministically() {
    let svg = ppc_plot::render_svg_string(&heat_figure()).unwrap();
    let texts = svg_texts(&svg);
    for t in [
        "3/3", "2/4", "0/3", "1/4", "0", "10", "50", "0 ms", "5 ms", "loss [%]", "jitter", "kept",
    ] {
        assert!(texts.iter().any(|x| x == t), "{t} missing from {texts:?}");
    }
    // The empty text of the NaN cell prints nothing; the cells' colours come from the ramp.
    assert_eq!(texts.iter().filter(|x| x.as_str() == "3/3").count(), 2);
    let hex = |c: plotters::style::RGBColor| format!("#{:02X}{:02X}{:02X}", c.0, c.1, c.2);
    for v in [0.0, 0.5, 1.0, 0.25] {
        let c = hex(ppc_plot::heat_color(v, (0.0, 1.0)));
        assert!(svg.to_uppercase().contains(&c), "{c} not drawn");
    }
    assert!(
        svg.to_uppercase().contains("#DDDDDD"),
        "the NaN cell is grey"
    );
    assert_eq!(svg, ppc_plot::render_svg_string(&heat_figure()).unwrap());
    let dir = tempfile::tempdir().unwrap();
    render(&heat_figure(), &dir.path().join("heat")).unwrap();
    let (png, _) = output_paths(&dir.path().join("heat"));
    assert_eq!(png_size(&fs::read(png).unwrap()), (1000, 44 + 320));
}

#[test]
fn heat_map_colours_run_from_the_first_to_the_last_anchor_and_clamp() {
    use plotters::style::RGBColor;
    use ppc_plot::heat_color;
    assert_eq!(heat_color(0.0, (0.0, 1.0)), RGBColor(0x44, 0x01, 0x54));
    assert_eq!(heat_color(1.0, (0.0, 1.0)), RGBColor(0xFD, 0xE7, 0x25));
    assert_eq!(heat_color(0.5, (0.0, 1.0)), RGBColor(0x21, 0x91, 0x8C));
    assert_eq!(heat_color(-3.0, (0.0, 1.0)), heat_color(0.0, (0.0, 1.0)));
    assert_eq!(heat_color(7.0, (0.0, 1.0)), heat_color(1.0, (0.0, 1.0)));
    // Midway between two anchors: the mean of their channels.
    let c = heat_color(0.125, (0.0, 1.0));
    assert_eq!(c, RGBColor(0x40, 0x2A, 0x70));
}

#[test]
fn heat_maps_of_the_wrong_shape_are_refused() {
    let mut f = heat_figure();
    f.panels[0].heatmap.as_mut().unwrap().values.pop();
    let e = ppc_plot::render_svg_string(&f).unwrap_err();
    assert!(
        matches!(e, PlotError::Invalid(ref m) if m.contains("2 rows of 3")),
        "{e}"
    );
    let mut f = heat_figure();
    f.panels[0].heatmap.as_mut().unwrap().range = (1.0, 1.0);
    assert!(ppc_plot::render_svg_string(&f).is_err());
}
