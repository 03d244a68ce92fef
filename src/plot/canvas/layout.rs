//! The figure's layout: title, caption lines, mode bar, panel grid and legend strip.

use super::panel::draw_panel;
use super::shapes::draw_marker;
use super::{pe, Figure, ModeBar, FONT, LABEL_SIZE, TITLE_SIZE};
use anyhow::Result;
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

impl Figure {
    /// Draws the figure on any plotters backend.
    pub fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<()> {
        root.fill(&WHITE).map_err(pe)?;
        let (w, h) = root.dim_in_pixel();
        // the title's size, shrunk (not below the label size) until it fits the width
        let mut size = TITLE_SIZE;
        while size > 20 {
            let font: TextStyle = (FONT, size).into_font().into();
            match root.estimate_text_size(&self.title, &font) {
                Ok((tw, _)) if tw + 40 > w => size -= 1,
                _ => break,
            }
        }
        let title_font = (FONT, size).into_font();
        let root_t = root
            .margin(6, 0, 0, 0)
            .titled(&self.title, title_font)
            .map_err(pe)?;
        let root_t = if self.subtitle.is_empty() {
            root_t
        } else {
            // one line if it fits at 20 px, else wrapped at its " · " separators
            let size = LABEL_SIZE - 4;
            let font: TextStyle = (FONT, size).into_font().into();
            let fits = |t: &str| {
                root_t
                    .estimate_text_size(t, &font)
                    .map_or(true, |(tw, _)| tw + 20 <= w)
            };
            let mut lines: Vec<String> = Vec::new();
            for part in self.subtitle.split(" · ") {
                match lines.last_mut() {
                    Some(l) if fits(&format!("{l} · {part}")) => {
                        l.push_str(" · ");
                        l.push_str(part);
                    }
                    _ if fits(part) => lines.push(part.to_string()),
                    // a part longer than the width: wrapped at its spaces
                    _ => {
                        let mut cur = String::new();
                        for word in part.split(' ') {
                            let next = if cur.is_empty() {
                                word.to_string()
                            } else {
                                format!("{cur} {word}")
                            };
                            if fits(&next) || cur.is_empty() {
                                cur = next;
                            } else {
                                lines.push(std::mem::replace(&mut cur, word.to_string()));
                            }
                        }
                        lines.push(cur);
                    }
                }
            }
            let line_h = size + 4;
            let (block, rest) = root_t.split_vertically(line_h * lines.len() as u32 + 6);
            let font = (FONT, size).into_font().color(&RGBColor(60, 60, 60));
            for (k, l) in lines.iter().enumerate() {
                block
                    .draw(&Text::new(
                        l.clone(),
                        (w as i32 / 2, 2 + (line_h * k as u32) as i32),
                        font.clone().pos(Pos::new(HPos::Center, VPos::Top)),
                    ))
                    .map_err(pe)?;
            }
            rest
        };
        // legend strip at the bottom
        let legend_rows = self.legend_layout(&root_t, w).len();
        let legend_h = if legend_rows == 0 {
            0
        } else {
            10 + 30 * legend_rows as u32
        };
        let (_, h_t) = root_t.dim_in_pixel();
        let (body, legend_area) = root_t.split_vertically(h_t.saturating_sub(legend_h).max(h / 4));
        let body = match &self.mode_bar {
            Some(bar) => {
                let (top, rest) = body.split_vertically(70);
                let xr = self
                    .panels
                    .first()
                    .map(|p| p.data_ranges().0)
                    .unwrap_or((0.0, 1.0));
                draw_mode_bar(&top, bar, xr)?;
                rest
            }
            None => body,
        };
        let (rows, cols) = self.grid;
        let areas = body.split_evenly((rows.max(1), cols.max(1)));
        for (panel, area) in self.panels.iter().zip(areas.iter()) {
            draw_panel(area, panel)?;
        }
        if legend_h > 0 {
            self.draw_legend(&legend_area, w)?;
        }
        Ok(())
    }

    /// Legend entries laid out in rows: `(row, x offset, entry)`.
    fn legend_layout<DB: DrawingBackend>(
        &self,
        area: &DrawingArea<DB, Shift>,
        w: u32,
    ) -> Vec<Vec<(i32, usize)>> {
        let font: TextStyle = (FONT, LABEL_SIZE).into_font().into();
        let mut rows: Vec<Vec<(i32, usize)>> = Vec::new();
        let mut x = 20i32;
        for (i, e) in self.legend.iter().enumerate() {
            let tw = area
                .estimate_text_size(&e.label, &font)
                .map(|s| s.0 as i32)
                .unwrap_or(10 * e.label.len() as i32);
            let item = 40 + tw + 28;
            if rows.is_empty() || (x + item > w as i32 - 20 && x > 20) {
                rows.push(Vec::new());
                x = 20;
            }
            rows.last_mut().unwrap().push((x, i));
            x += item;
        }
        rows
    }

    fn draw_legend<DB: DrawingBackend>(&self, area: &DrawingArea<DB, Shift>, w: u32) -> Result<()> {
        let font = (FONT, LABEL_SIZE).into_font().color(&BLACK);
        let rows = self.legend_layout(area, w);
        for (r, row) in rows.iter().enumerate() {
            // centre the row
            let last = row.last().map(|&(x, i)| {
                let tw = area
                    .estimate_text_size(&self.legend[i].label, &font)
                    .map(|s| s.0 as i32)
                    .unwrap_or(0);
                x + 40 + tw
            });
            let shift = ((w as i32 - last.unwrap_or(0)) / 2 - 20).max(0);
            let y = 8 + 30 * r as i32 + 12;
            for &(x, i) in row {
                let e = &self.legend[i];
                let x = x + shift;
                if let Some(m) = e.marker {
                    // a ringed entry: the ring on a light marker
                    let fill = if e.hatched {
                        RGBColor(200, 200, 200)
                    } else {
                        e.color
                    };
                    draw_marker(area, (x + 15, y), m, fill)?;
                    if e.hatched {
                        area.draw(&Circle::new((x + 15, y), 11, BLACK.stroke_width(2)))
                            .map_err(pe)?;
                    }
                } else if e.filled {
                    area.draw(&Rectangle::new(
                        [(x, y - 9), (x + 30, y + 9)],
                        e.color.mix(0.7).filled(),
                    ))
                    .map_err(pe)?;
                    if e.hatched {
                        for k in 0..4 {
                            let x0 = x + k * 10 - 9;
                            let seg = [
                                (x0.max(x), y + 9 - (x0.max(x) - x0)),
                                (
                                    (x0 + 18).min(x + 30),
                                    y - 9 + ((x0 + 18) - (x0 + 18).min(x + 30)),
                                ),
                            ];
                            area.draw(&PathElement::new(
                                seg.to_vec(),
                                BLACK.mix(0.7).stroke_width(2),
                            ))
                            .map_err(pe)?;
                        }
                    }
                } else if e.dashed {
                    for k in 0..3 {
                        let x0 = x + k * 12;
                        area.draw(&PathElement::new(
                            vec![(x0, y), (x0 + 7, y)],
                            e.color.stroke_width(3),
                        ))
                        .map_err(pe)?;
                    }
                } else {
                    area.draw(&PathElement::new(
                        vec![(x, y), (x + 30, y)],
                        e.color.stroke_width(3),
                    ))
                    .map_err(pe)?;
                }
                area.draw(&Text::new(
                    e.label.clone(),
                    (x + 40, y),
                    font.clone().pos(Pos::new(HPos::Left, VPos::Center)),
                ))
                .map_err(pe)?;
            }
        }
        Ok(())
    }
}

fn draw_mode_bar<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    bar: &ModeBar,
    xr: (f64, f64),
) -> Result<()> {
    let mut chart = ChartBuilder::on(area)
        .margin_left(10)
        .margin_right(20)
        .margin_top(5)
        .y_label_area_size(95)
        .build_cartesian_2d(xr.0..xr.1, 0.0..1.0)
        .map_err(pe)?;
    let font = (FONT, LABEL_SIZE).into_font().color(&BLACK);
    chart
        .draw_series(bar.segments.iter().zip(&bar.colors).map(|((a, b, _), c)| {
            Rectangle::new(
                [(a.max(xr.0), 0.0), (b.min(xr.1), 1.0)],
                c.mix(0.45).filled(),
            )
        }))
        .map_err(pe)?;
    chart
        .draw_series(bar.segments.iter().map(|(a, b, _)| {
            Rectangle::new(
                [(a.max(xr.0), 0.0), (b.min(xr.1), 1.0)],
                BLACK.stroke_width(1),
            )
        }))
        .map_err(pe)?;
    let px_per_s = area.dim_in_pixel().0 as f64 / (xr.1 - xr.0).max(1e-9);
    for (a, b, m) in &bar.segments {
        let (a, b) = (a.max(xr.0), b.min(xr.1));
        let tw = area
            .estimate_text_size(m, &font)
            .map(|s| s.0 as f64)
            .unwrap_or(100.0);
        if (b - a) * px_per_s > tw + 8.0 {
            chart
                .draw_series(std::iter::once(Text::new(
                    m.clone(),
                    (0.5 * (a + b), 0.5),
                    font.clone().pos(Pos::new(HPos::Center, VPos::Center)),
                )))
                .map_err(pe)?;
        }
    }
    // axis caption to the left
    area.draw(&Text::new(
        "mode".to_string(),
        (12, area.dim_in_pixel().1 as i32 / 2),
        font.pos(Pos::new(HPos::Left, VPos::Center)),
    ))
    .map_err(pe)?;
    Ok(())
}
