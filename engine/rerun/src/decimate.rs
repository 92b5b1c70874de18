//! Decimation of a run's ticks to the rate a viewer plays: the ticks nearest to a regular time
//! grid.

/// The indices of the ticks kept when `times_s` (tick times in s, ascending) is shown at `rate_hz`.
///
/// The grid is `t_0 + k / rate_hz` for k = 0, 1, ... up to the last tick's time (computed per k,
/// not accumulated, so it does not drift over a long run). For each grid point the tick nearest to
/// it is kept (the earlier one on a tie), each tick at most once, so a rate above the servo rate
/// keeps every tick. The last tick is always kept as well, so the end of a run (where a failed run
/// stopped) is always shown. Ticks are never interpolated: every value logged is one the run
/// recorded.
///
/// With the servo at 2500 Hz and `rate_hz` = 50 this keeps ticks 0, 50, 100, ... and the last.
pub fn decimate(times_s: &[f64], rate_hz: f64) -> Vec<usize> {
    let (Some(&first), Some(&last)) = (times_s.first(), times_s.last()) else {
        return Vec::new();
    };
    let mut kept: Vec<usize> = Vec::new();
    let mut j = 0;
    for k in 0usize.. {
        let grid_s = first + k as f64 / rate_hz;
        if grid_s > last || !grid_s.is_finite() {
            break;
        }
        // Ticks are ascending, so the nearest tick never moves backwards as the grid advances.
        while j + 1 < times_s.len() && (times_s[j + 1] - grid_s).abs() < (times_s[j] - grid_s).abs()
        {
            j += 1;
        }
        if kept.last() != Some(&j) {
            kept.push(j);
        }
    }
    let last_index = times_s.len() - 1;
    if kept.last() != Some(&last_index) {
        kept.push(last_index);
    }
    kept
}

#[cfg(test)]
mod tests {
    use super::decimate;

    #[test]
    fn keeps_every_fiftieth_tick_and_the_last() {
        let times: Vec<f64> = (0..1250).map(|j| j as f64 * 0.0004).collect();
        let kept = decimate(&times, 50.0);
        let mut expected: Vec<usize> = (0..1250).step_by(50).collect();
        expected.push(1249);
        assert_eq!(kept, expected);
    }

    #[test]
    fn nearest_tick_to_an_off_grid_rate() {
        // 0.4 ms ticks at 3 Hz: grid 0, 0.3333, 0.6667 s; ticks 0, 833 (0.3332), 1667 (0.6668 s).
        let times: Vec<f64> = (0..2000).map(|j| j as f64 * 0.0004).collect();
        assert_eq!(decimate(&times, 3.0), vec![0, 833, 1667, 1999]);
    }

    #[test]
    fn a_rate_above_the_servo_rate_keeps_every_tick_once() {
        let times: Vec<f64> = (0..10).map(|j| 1.0 + j as f64 * 0.0004).collect();
        assert_eq!(decimate(&times, 1e5), (0..10).collect::<Vec<_>>());
        assert_eq!(decimate(&[], 50.0), Vec::<usize>::new());
        assert_eq!(decimate(&[0.5], 50.0), vec![0]);
    }
}
