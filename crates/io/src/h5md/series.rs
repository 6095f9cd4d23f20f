//! Appending: time-dependent elements, observables, particle frames and samples.

use super::*;

/// One time-dependent element being written.
#[derive(Debug)]
pub(crate) struct Series {
    /// Absolute path of the element group.
    pub(crate) path: String,
    pub(crate) step: Dataset,
    pub(crate) time: Dataset,
    pub(crate) value: Dataset,
    /// Shape of one sample of `value`.
    pub(crate) row: Vec<usize>,
    pub(crate) len: usize,
    pub(crate) last: Option<(i64, f64)>,
    /// False when `step` and `time` are hard links to another series' (its clock), which
    /// writes them: this series' appends write only `value` (and check the same order rules).
    pub(crate) owns_clock: bool,
}

impl Series {
    pub(crate) fn row_len(&self) -> usize {
        self.row.iter().product()
    }

    /// Sets the attribute [`REDUCED_UNIT_ATTR`] of the `value` dataset (`of_time`: of `time`).
    pub(crate) fn set_reduced_unit(&self, ctx: &Ctx, of_time: bool, text: &str) -> Result<()> {
        let (ds, what) = if of_time {
            (&self.time, "time")
        } else {
            (&self.value, "value")
        };
        let owner = format!("dataset {}/{what}", self.path);
        let object = attr_object(REDUCED_UNIT_ATTR, &owner);
        let v = to_varlen(ctx, &object, text)?;
        if ds
            .attr_names()
            .map_err(ctx.h5(&owner))?
            .iter()
            .any(|n| n == REDUCED_UNIT_ATTR)
        {
            return Err(ctx.input(object, "is already set"));
        }
        ds.new_attr::<VarLenUnicode>()
            .create(REDUCED_UNIT_ATTR)
            .and_then(|a| a.write_scalar(&v))
            .map_err(ctx.h5(object))
    }

    /// Checks an append without writing anything.
    pub(crate) fn check(&self, ctx: &Ctx, step: i64, time: f64, row_len: usize) -> Result<()> {
        if row_len != self.row_len() {
            return Err(ctx.input(
                format!("dataset {}/value", self.path),
                format!(
                    "a sample has {} values (shape {:?}), got {row_len}",
                    self.row_len(),
                    self.row
                ),
            ));
        }
        if !time.is_finite() {
            return Err(ctx.input(
                format!("dataset {}/time", self.path),
                format!("time must be finite, got {time}"),
            ));
        }
        if let Some((last_step, last_time)) = self.last {
            if step < last_step {
                return Err(ctx.input(
                    format!("dataset {}/step", self.path),
                    format!("step {step} is before the previous step {last_step}"),
                ));
            }
            if time < last_time {
                return Err(ctx.input(
                    format!("dataset {}/time", self.path),
                    format!("time {time} is before the previous time {last_time}"),
                ));
            }
        }
        Ok(())
    }

    /// Appends one sample; on failure tries to shrink the datasets back to the previous length.
    pub(crate) fn append<T: H5Type + Copy>(
        &mut self,
        ctx: &Ctx,
        step: i64,
        time: f64,
        row: &[T],
    ) -> Result<()> {
        self.check(ctx, step, time, row.len())?;
        let n = self.len;
        let result = self.write_at(ctx, n, step, time, row);
        match result {
            Ok(()) => {
                self.len = n + 1;
                self.last = Some((step, time));
                Ok(())
            }
            Err(e) => {
                let mut value_shape = vec![n];
                value_shape.extend_from_slice(&self.row);
                let _ = self.value.resize(value_shape);
                if self.owns_clock {
                    let _ = self.time.resize(n);
                    let _ = self.step.resize(n);
                }
                Err(e)
            }
        }
    }

    /// Appends `steps.len()` samples at once (`rows` holds them one after the other): the
    /// same datasets and values as that many [`Series::append`] calls, in one resize and one
    /// write per dataset. On failure the datasets are shrunk back to the previous length.
    pub(crate) fn append_block(
        &mut self,
        ctx: &Ctx,
        steps: &[i64],
        times: &[f64],
        rows: &[f64],
    ) -> Result<()> {
        let m = steps.len();
        let row_len = self.row_len();
        if times.len() != m || rows.len() != m * row_len {
            return Err(ctx.input(
                format!("dataset {}/value", self.path),
                format!(
                    "a block of {m} steps needs {m} times and {} values (rows of {row_len}), got \
                     {} and {}",
                    m * row_len,
                    times.len(),
                    rows.len()
                ),
            ));
        }
        let mut last = self.last;
        for (&step, &time) in steps.iter().zip(times) {
            let probe = Series {
                last,
                ..self.shallow()
            };
            probe.check(ctx, step, time, row_len)?;
            last = Some((step, time));
        }
        if m == 0 {
            return Ok(());
        }
        let n = self.len;
        let result = self.write_block(ctx, n, steps, times, rows);
        match result {
            Ok(()) => {
                self.len = n + m;
                self.last = last;
                Ok(())
            }
            Err(e) => {
                let mut value_shape = vec![n];
                value_shape.extend_from_slice(&self.row);
                let _ = self.value.resize(value_shape);
                if self.owns_clock {
                    let _ = self.time.resize(n);
                    let _ = self.step.resize(n);
                }
                Err(e)
            }
        }
    }

    /// A copy of the bookkeeping (the datasets are shared handles) for checks.
    pub(crate) fn shallow(&self) -> Series {
        Series {
            path: self.path.clone(),
            step: self.step.clone(),
            time: self.time.clone(),
            value: self.value.clone(),
            row: self.row.clone(),
            len: self.len,
            last: self.last,
            owns_clock: self.owns_clock,
        }
    }

    pub(crate) fn write_block(
        &self,
        ctx: &Ctx,
        n: usize,
        steps: &[i64],
        times: &[f64],
        rows: &[f64],
    ) -> Result<()> {
        let m = steps.len();
        let range = || Hyperslab::from(vec![SliceOrIndex::from(n..n + m)]);
        let grow = |ds: &Dataset, what: &str, row: &[usize]| -> Result<()> {
            let mut shape = vec![n + m];
            shape.extend_from_slice(row);
            ds.resize(shape)
                .map_err(ctx.h5(format!("dataset {}/{what}", self.path)))
        };
        grow(&self.value, "value", &self.row)?;
        let object = format!("dataset {}/value", self.path);
        let written = match *self.row {
            [] => self.value.write_slice(rows, range()),
            [1] => write_block_rows::<1>(&self.value, n, rows),
            [2] => write_block_rows::<2>(&self.value, n, rows),
            [3] => write_block_rows::<3>(&self.value, n, rows),
            _ => {
                // Wider rows (frames): one row at a time.
                let row_len = self.row_len();
                for (k, row) in rows.chunks_exact(row_len).enumerate() {
                    write_row(
                        ctx,
                        &self.value,
                        &format!("{}/value", self.path),
                        n + k,
                        &self.row,
                        row,
                    )?;
                }
                Ok(())
            }
        };
        written.map_err(ctx.h5(object))?;
        if !self.owns_clock {
            return Ok(());
        }
        grow(&self.time, "time", &[])?;
        self.time
            .write_slice(times, range())
            .map_err(ctx.h5(format!("dataset {}/time", self.path)))?;
        grow(&self.step, "step", &[])?;
        self.step
            .write_slice(steps, range())
            .map_err(ctx.h5(format!("dataset {}/step", self.path)))?;
        Ok(())
    }

    pub(crate) fn write_at<T: H5Type + Copy>(
        &self,
        ctx: &Ctx,
        n: usize,
        step: i64,
        time: f64,
        row: &[T],
    ) -> Result<()> {
        write_row(
            ctx,
            &self.value,
            &format!("{}/value", self.path),
            n,
            &self.row,
            row,
        )?;
        if !self.owns_clock {
            return Ok(());
        }
        write_row(
            ctx,
            &self.time,
            &format!("{}/time", self.path),
            n,
            &[],
            &[time],
        )?;
        write_row(
            ctx,
            &self.step,
            &format!("{}/step", self.path),
            n,
            &[],
            &[step],
        )?;
        Ok(())
    }
}

/// Grows `ds` to n + 1 rows and writes `data` (one row of shape `row`) at row n.
///
/// hdf5-metno links another `ndarray` than this crate, so the rows are handed over as slices
/// (1-D views) or slices of arrays (2-D views), which convert to any `ndarray` version.
pub(crate) fn write_row<T: H5Type + Copy>(
    ctx: &Ctx,
    ds: &Dataset,
    path: &str,
    n: usize,
    row: &[usize],
    data: &[T],
) -> Result<()> {
    let object = format!("dataset {path}");
    if data.len() != row.iter().product::<usize>() {
        return Err(ctx.input(
            &object,
            format!("a sample has shape {row:?}, got {} values", data.len()),
        ));
    }
    let mut shape = vec![n + 1];
    shape.extend_from_slice(row);
    ds.resize(shape).map_err(ctx.h5(&object))?;
    let written = match *row {
        [] => ds.write_slice(data, Hyperslab::from(vec![SliceOrIndex::from(n..n + 1)])),
        [_] => ds.write_slice(
            data,
            Hyperslab::from(vec![SliceOrIndex::from(n), SliceOrIndex::from(..)]),
        ),
        [_, 2] => write_frame::<T, 2>(ds, n, data),
        [_, 3] => write_frame::<T, 3>(ds, n, data),
        _ => return Err(ctx.input(&object, format!("unsupported sample shape {row:?}"))),
    };
    written.map_err(ctx.h5(object))
}

/// Writes rows `n..n + m` of width `W` of an (n, W) dataset from `data` (m W values).
pub(crate) fn write_block_rows<const W: usize>(
    ds: &Dataset,
    n: usize,
    data: &[f64],
) -> hdf5::Result<()> {
    let rows: Vec<[f64; W]> = data
        .chunks_exact(W)
        .map(|c| std::array::from_fn(|k| c[k]))
        .collect();
    ds.write_slice::<_, f64, _, _>(
        &rows[..],
        Hyperslab::from(vec![
            SliceOrIndex::from(n..n + rows.len()),
            SliceOrIndex::from(..),
        ]),
    )
}

/// Writes one (N, D) frame at row n of an (n, N, D) dataset.
pub(crate) fn write_frame<T: H5Type + Copy, const D: usize>(
    ds: &Dataset,
    n: usize,
    data: &[T],
) -> hdf5::Result<()> {
    let rows: Vec<[T; D]> = data
        .chunks_exact(D)
        .map(|c| std::array::from_fn(|k| c[k]))
        .collect();
    ds.write_slice::<_, T, _, _>(
        &rows[..],
        Hyperslab::from(vec![
            SliceOrIndex::from(n),
            SliceOrIndex::from(..),
            SliceOrIndex::from(..),
        ]),
    )
}

/// Appends samples to one observable.
#[derive(Debug)]
pub struct ObservableWriter {
    pub(crate) ctx: Ctx,
    pub(crate) series: Series,
    pub(crate) width: usize,
}

impl ObservableWriter {
    /// Appends one sample. `value.len()` must be the width (1 for a scalar observable); `step`
    /// and `time` must not decrease and `time` must be finite. On error nothing is appended.
    pub fn append(&mut self, step: i64, time: f64, value: &[f64]) -> Result<()> {
        self.series.append(&self.ctx, step, time, value)
    }

    /// Appends `steps.len()` samples at once, `values` holding `width` numbers per sample one
    /// sample after the other: the same datasets and values as that many [`Self::append`]
    /// calls, in one resize and one write per dataset (for runs that buffer their samples and
    /// write the file at the end; the same calls on the same data give the same bytes). The
    /// same checks; on error nothing is appended.
    pub fn append_block(&mut self, steps: &[i64], times: &[f64], values: &[f64]) -> Result<()> {
        self.series.append_block(&self.ctx, steps, times, values)
    }

    /// Appends one sample of a scalar (or width-1) observable.
    pub fn append_scalar(&mut self, step: i64, time: f64, value: f64) -> Result<()> {
        self.append(step, time, &[value])
    }

    /// Number of samples written.
    pub fn len(&self) -> usize {
        self.series.len
    }

    /// True before the first sample.
    pub fn is_empty(&self) -> bool {
        self.series.len == 0
    }

    /// Values per sample (1 for a scalar observable).
    pub fn width(&self) -> usize {
        self.width
    }

    /// Absolute path of the observable's group, e.g. "/observables/temperature".
    pub fn name(&self) -> &str {
        &self.series.path
    }
}

/// Appends frames to the particle data of one particles group.
#[derive(Debug)]
pub struct ParticlesWriter {
    pub(crate) ctx: Ctx,
    /// e.g. "/particles/all".
    pub(crate) group: String,
    pub(crate) n_particles: usize,
    pub(crate) dimension: usize,
    /// The fixed box, appended to `box_edges` with every frame.
    pub(crate) edges: Vec<f64>,
    pub(crate) position: Option<Series>,
    pub(crate) image: Option<Series>,
    pub(crate) velocity: Option<Series>,
    /// `box/edges` as a time-dependent element (present whenever a field is).
    pub(crate) box_edges: Option<Series>,
    /// `angular_velocity` of rough particles ([`H5mdWriter::add_angular_velocity`]), on the
    /// fields' clock.
    pub(crate) angular_velocity: Option<Series>,
}

impl ParticlesWriter {
    /// Appends one frame, and the box's row for it. Each field that was requested must be given
    /// (and only those), as a flattened N·d array in particle-major order (`x0, y0, [z0,] x1,
    /// ...`). On an input error nothing is appended.
    pub fn append_frame(
        &mut self,
        step: i64,
        time: f64,
        position: Option<&[f64]>,
        image: Option<&[i32]>,
        velocity: Option<&[f64]>,
    ) -> Result<()> {
        let ctx = &self.ctx;
        let checks = [
            (
                "position",
                self.position.as_ref(),
                position.map(<[f64]>::len),
            ),
            ("image", self.image.as_ref(), image.map(<[i32]>::len)),
            (
                "velocity",
                self.velocity.as_ref(),
                velocity.map(<[f64]>::len),
            ),
        ];
        for (name, series, given) in checks {
            match (series, given) {
                (Some(s), Some(len)) => s.check(ctx, step, time, len)?,
                (Some(_), None) => {
                    return Err(ctx.input(
                        format!("group {}/{name}", self.group),
                        "this field was requested but the frame does not give it",
                    ))
                }
                (None, Some(_)) => {
                    return Err(ctx.input(
                        format!("group {}/{name}", self.group),
                        "the frame gives this field but it was not requested",
                    ))
                }
                (None, None) => {}
            }
        }
        if let (Some(s), Some(v)) = (self.position.as_mut(), position) {
            s.append(ctx, step, time, v)?;
        }
        if let (Some(s), Some(v)) = (self.image.as_mut(), image) {
            s.append(ctx, step, time, v)?;
        }
        if let (Some(s), Some(v)) = (self.velocity.as_mut(), velocity) {
            s.append(ctx, step, time, v)?;
        }
        if let Some(s) = self.box_edges.as_mut() {
            s.append(ctx, step, time, &self.edges)?;
        }
        Ok(())
    }

    /// Sets the attribute [`REDUCED_UNIT_ATTR`] (see "Units" in the module docs) of the dataset
    /// `what` names: "position", "velocity" (their `value`), "box" (`box/edges/value`) or
    /// "time" (the `time` dataset the fields and the box share).
    pub fn set_reduced_unit(&self, what: &str, text: &str) -> Result<()> {
        let fields = [&self.position, &self.image, &self.velocity];
        let (series, of_time) = match what {
            "position" => (self.position.as_ref(), false),
            "velocity" => (self.velocity.as_ref(), false),
            "angular_velocity" => (self.angular_velocity.as_ref(), false),
            "box" => (self.box_edges.as_ref(), false),
            "time" => (fields.into_iter().flatten().next(), true),
            _ => (None, false),
        };
        match series {
            Some(s) => s.set_reduced_unit(&self.ctx, of_time, text),
            None => Err(self.ctx.input(
                format!("group {}/{what}", self.group),
                "no such time-dependent dataset in this particles group (allowed: position, \
                 velocity, box, time of the fields written)",
            )),
        }
    }

    /// Appends the angular velocities of the frame just appended by
    /// [`ParticlesWriter::append_frame`] (same `step` and `time`; `N w` values, particle-major,
    /// `w` the width given to [`H5mdWriter::add_angular_velocity`]). Only after that call, once
    /// per frame.
    pub fn append_angular_velocity(&mut self, step: i64, time: f64, values: &[f64]) -> Result<()> {
        let frames = self.len();
        match self.angular_velocity.as_mut() {
            Some(s) if s.len + 1 == frames => s.append(&self.ctx, step, time, values),
            Some(s) => Err(self.ctx.input(
                format!("dataset {}/value", s.path),
                format!(
                    "one row per frame, after append_frame: {} rows for {frames} frames",
                    s.len
                ),
            )),
            None => Err(self.ctx.input(
                format!("group {}/angular_velocity", self.group),
                "not requested (H5mdWriter::add_angular_velocity)",
            )),
        }
    }

    /// Number of frames written (of the first requested field).
    pub fn len(&self) -> usize {
        [&self.position, &self.image, &self.velocity]
            .into_iter()
            .flatten()
            .map(|s| s.len)
            .next()
            .unwrap_or(0)
    }

    /// True before the first frame.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Number of particles N.
    pub fn n_particles(&self) -> usize {
        self.n_particles
    }

    /// Space dimension d.
    pub fn dimension(&self) -> usize {
        self.dimension
    }
}

/// One sample appended to several series at the same (step, time), then flushed once. An error
/// in one append leaves the series appended before it one sample longer; the error names the
/// series that failed.
///
///
/// ```no_run
/// # use haff_io::h5md::{H5mdError, H5mdWriter, ObservableWriter};
/// # fn demo(
/// #     writer: &H5mdWriter,
/// #     temperature: &mut ObservableWriter,
/// #     momentum: &mut ObservableWriter,
/// # ) -> Result<(), H5mdError> {
/// let mut s = writer.sample(100, 2.5);
/// s.scalar(temperature, 0.8)?.observable(momentum, &[0.0, 0.0, 0.0])?;
/// s.flush()?;
/// # Ok(())
/// # }
/// ```
#[derive(Debug)]
pub struct Sample<'w> {
    pub(crate) writer: &'w H5mdWriter,
    pub(crate) step: i64,
    pub(crate) time: f64,
}

impl Sample<'_> {
    pub(crate) fn same_file(&self, ctx: &Ctx, object: &str) -> Result<()> {
        if ctx.path != self.writer.ctx.path {
            return Err(self.writer.ctx.input(
                object,
                format!("belongs to another file, {}", ctx.path.display()),
            ));
        }
        Ok(())
    }

    /// Appends `value` to `obs`.
    pub fn observable(&mut self, obs: &mut ObservableWriter, value: &[f64]) -> Result<&mut Self> {
        self.same_file(&obs.ctx, &format!("group {}", obs.series.path))?;
        obs.append(self.step, self.time, value)?;
        Ok(self)
    }

    /// Appends the scalar `value` to `obs`.
    pub fn scalar(&mut self, obs: &mut ObservableWriter, value: f64) -> Result<&mut Self> {
        self.observable(obs, &[value])
    }

    /// Appends a frame to `particles`, see [`ParticlesWriter::append_frame`].
    pub fn frame(
        &mut self,
        particles: &mut ParticlesWriter,
        position: Option<&[f64]>,
        image: Option<&[i32]>,
        velocity: Option<&[f64]>,
    ) -> Result<&mut Self> {
        self.same_file(&particles.ctx, &format!("group {}", particles.group))?;
        particles.append_frame(self.step, self.time, position, image, velocity)?;
        Ok(self)
    }

    /// Flushes the file.
    pub fn flush(self) -> Result<()> {
        self.writer.flush()
    }
}
