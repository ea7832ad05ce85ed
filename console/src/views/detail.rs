//! One robot in detail: live charts (base height, roll/pitch, joint torques with the limit, hip − knee torque),
//! recent events and loop stats.

use ratatui::layout::{Constraint, Layout, Rect};
use ratatui::style::{Color, Style};
use ratatui::symbols::Marker;
use ratatui::text::{Line, Span};
use ratatui::widgets::{Axis, Block, Chart, Dataset, GraphType, List, ListItem, Paragraph};
use ratatui::Frame;

use super::style;
use crate::app::App;
use crate::history::History;
use crate::model::{RobotView, LEG_NAMES};

pub fn draw(frame: &mut Frame, area: Rect, app: &App, id: &str) {
    let Some(r) = app.fleet.get(id) else {
        let msg = format!("Robot {id} is not known (any more). Esc returns to the fleet.");
        frame.render_widget(Paragraph::new(msg).block(Block::bordered()), area);
        return;
    };
    let [summary, charts, bottom] = Layout::vertical([
        Constraint::Length(3),
        Constraint::Min(8),
        Constraint::Length(8),
    ])
    .areas(area);
    draw_summary(frame, summary, r, app);
    let [left, right] = Layout::horizontal([Constraint::Percentage(50); 2]).areas(charts);
    let [height, rp] = Layout::vertical([Constraint::Percentage(50); 2]).areas(left);
    let [tau, hk] = Layout::vertical([Constraint::Percentage(50); 2]).areas(right);
    let c = &r.charts;
    line_chart(
        frame,
        height,
        " base height (m) ",
        &[("h", &c.base_height)],
        None,
    );
    line_chart(
        frame,
        rp,
        " roll / pitch (rad) ",
        &[("roll", &c.roll), ("pitch", &c.pitch)],
        None,
    );
    let limit = r.tau_limit.iter().copied().fold(0.0f32, f32::max);
    let joints: Vec<(String, &History)> = c
        .tau
        .iter()
        .enumerate()
        .map(|(j, h)| (format!("j{j}"), h))
        .collect();
    let joints: Vec<(&str, &History)> = joints.iter().map(|(n, h)| (n.as_str(), *h)).collect();
    line_chart(
        frame,
        tau,
        " joint torque (N·m), limit dashed ",
        &joints,
        Some(f64::from(limit)),
    );
    let legs: Vec<(&str, &History)> = LEG_NAMES
        .iter()
        .copied()
        .zip(c.hip_minus_knee.iter())
        .collect();
    line_chart(
        frame,
        hk,
        " hip − knee torque (N·m) ",
        &legs,
        Some(f64::from(limit)),
    );
    let [events, stats] =
        Layout::horizontal([Constraint::Min(30), Constraint::Length(34)]).areas(bottom);
    draw_events(frame, events, r, app);
    draw_stats(frame, stats, r);
}

fn draw_summary(frame: &mut Frame, area: Rect, r: &RobotView, app: &App) {
    let upright = if r.upright {
        Span::raw("upright")
    } else {
        Span::styled("NOT UPRIGHT", style::bad())
    };
    let line = Line::from(vec![
        Span::styled(format!(" {} ", r.id), style::title()),
        Span::styled(format!(" {} ", r.mode_label()), style::mode(r.mode)),
        Span::raw(format!(
            "  policy {}  height {:.2} m  ",
            r.policy_id, r.base_height
        )),
        upright,
        Span::raw(format!(
            "  roll {:+.2} pitch {:+.2}  lease {}  {}  {}",
            r.roll,
            r.pitch,
            r.lease_holder.as_deref().unwrap_or("free"),
            if r.simulated { "sim" } else { "hardware" },
            if r.online {
                format!("seen {:.1}s ago", r.age(app.now).as_secs_f32())
            } else {
                "OFFLINE".into()
            },
        )),
    ]);
    frame.render_widget(
        Paragraph::new(line).block(Block::bordered().title(" robot (Esc: fleet) ")),
        area,
    );
}

fn line_chart(
    frame: &mut Frame,
    area: Rect,
    title: &str,
    series: &[(&str, &History)],
    limit: Option<f64>,
) {
    let mut points: Vec<Vec<(f64, f64)>> = Vec::with_capacity(series.len());
    let (mut t0, mut t1, mut lo, mut hi) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
    for (_, h) in series {
        let mut v = Vec::with_capacity(h.len());
        h.copy_into(&mut v);
        if let (Some((a, b)), Some((l, u))) = (h.time_range(), h.value_range()) {
            (t0, t1, lo, hi) = (t0.min(a), t1.max(b), lo.min(l), hi.max(u));
        }
        points.push(v);
    }
    if t0 > t1 {
        frame.render_widget(
            Paragraph::new("no samples yet").block(Block::bordered().title(title)),
            area,
        );
        return;
    }
    let limit_lines = limit.map(|l| [[(t0, l), (t1, l)], [(t0, -l), (t1, -l)]]);
    if let Some(l) = limit {
        (lo, hi) = (lo.min(-l), hi.max(l));
    }
    if hi - lo < 1e-3 {
        (lo, hi) = (lo - 0.5, hi + 0.5);
    }
    let pad = 0.05 * (hi - lo);
    let mut sets: Vec<Dataset> = series
        .iter()
        .zip(&points)
        .enumerate()
        .map(|(i, ((name, _), pts))| {
            Dataset::default()
                .name(*name)
                .marker(Marker::Braille)
                .graph_type(GraphType::Line)
                .style(Style::new().fg(style::SERIES[i % style::SERIES.len()]))
                .data(pts)
        })
        .collect();
    if let Some(lines) = &limit_lines {
        for (k, pts) in lines.iter().enumerate() {
            let set = Dataset::default()
                .marker(Marker::Dot)
                .graph_type(GraphType::Line)
                .style(Style::new().fg(Color::Red))
                .data(pts);
            sets.push(if k == 0 {
                set.name(format!("±{:.0}", limit.unwrap_or(0.0)))
            } else {
                set
            });
        }
    }
    let x_span = (t1 - t0).max(1e-3);
    let chart = Chart::new(sets)
        .block(Block::bordered().title(title))
        .x_axis(
            Axis::default()
                .bounds([t0, t0 + x_span])
                .labels([format!("-{x_span:.0}s"), "now".to_string()])
                .style(style::dim()),
        )
        .y_axis(
            Axis::default()
                .bounds([lo - pad, hi + pad])
                .labels([format!("{:.2}", lo), format!("{:.2}", hi)])
                .style(style::dim()),
        )
        .hidden_legend_constraints((Constraint::Percentage(40), Constraint::Percentage(60)));
    frame.render_widget(chart, area);
}

fn draw_events(frame: &mut Frame, area: Rect, r: &RobotView, app: &App) {
    let rows = area.height.saturating_sub(2) as usize;
    let items: Vec<ListItem> = r
        .events
        .iter()
        .rev()
        .take(rows)
        .map(|(t, text)| {
            let ago = app.now.saturating_sub(*t).as_secs_f32();
            ListItem::new(format!("{ago:>6.1}s ago  {text}"))
        })
        .collect();
    let list = if items.is_empty() {
        List::new([ListItem::new(Span::styled("no events yet", style::dim()))])
    } else {
        List::new(items)
    };
    frame.render_widget(list.block(Block::bordered().title(" recent events ")), area);
}

fn draw_stats(frame: &mut Frame, area: Rect, r: &RobotView) {
    let s = r.loop_stats;
    let missed = if s.missed > 0 {
        Span::styled(format!("{}", s.missed), style::bad())
    } else {
        Span::raw("0")
    };
    let lines = vec![
        Line::raw(format!("period p50  {:>8.0} µs", s.p50_us)),
        Line::raw(format!("period p99  {:>8.0} µs", s.p99_us)),
        Line::raw(format!("period max  {:>8.0} µs", s.max_us)),
        Line::from(vec![Span::raw("missed      "), missed]),
        Line::raw(format!(
            "link        {}",
            r.latency
                .map_or("-".into(), |l| format!("{:.1} ms", l.as_secs_f64() * 1e3))
        )),
    ];
    frame.render_widget(
        Paragraph::new(lines).block(Block::bordered().title(" control loop ")),
        area,
    );
}
