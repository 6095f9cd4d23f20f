//! Writing: the file, its `/h5md` and `/parameters` groups, particles groups and application groups.

use super::*;

/// Writes one H5MD file. Created with [`H5mdWriter::create`]; the file is closed when the writer
/// and every appender made from it are dropped.
#[derive(Debug)]
pub struct H5mdWriter {
    pub(crate) file: File,
    pub(crate) ctx: Ctx,
    /// Samples the caller will write per observable, if known ([`H5mdWriter::expect_rows`]).
    pub(crate) expected_rows: Option<usize>,
}

impl H5mdWriter {
    /// Creates a new file at `path` and writes `/h5md` and `/parameters`. Fails with
    /// [`H5mdError::AlreadyExists`] (leaving the file untouched) if `path` exists.
    pub fn create(path: &Path, info: &RunInfo) -> Result<Self> {
        let ctx = Ctx::new(path);
        match std::fs::symlink_metadata(path) {
            Ok(_) => {
                return Err(H5mdError::AlreadyExists {
                    path: path.to_path_buf(),
                })
            }
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => {}
            Err(error) => {
                return Err(H5mdError::Io {
                    path: path.to_path_buf(),
                    error,
                })
            }
        }
        // `create_excl` fails rather than truncating if the file appeared meanwhile.
        let file = match File::with_options()
            .with_fcpl(|fcpl| fcpl.obj_track_times(false))
            .create_excl(path)
        {
            Ok(file) => file,
            Err(_) if path.exists() => {
                return Err(H5mdError::AlreadyExists {
                    path: path.to_path_buf(),
                })
            }
            Err(e) => return Err(ctx.h5("file (create)")(e)),
        };
        let writer = Self {
            file,
            ctx,
            expected_rows: None,
        };
        if let Err(e) = writer.write_header(info) {
            drop(writer);
            // The file is ours and half written: do not leave it behind.
            let _ = std::fs::remove_file(path);
            return Err(e);
        }
        Ok(writer)
    }

    pub(crate) fn write_header(&self, info: &RunInfo) -> Result<()> {
        if info.author.trim().is_empty() {
            return Err(self.ctx.input(
                attr_object("name", "group /h5md/author"),
                "the author name is empty (H5MD requires one)",
            ));
        }
        if info.creator_version.trim().is_empty() {
            return Err(self.ctx.input(
                attr_object("version", "group /h5md/creator"),
                "the creator version is empty (H5MD requires one)",
            ));
        }
        let h5md = self.new_group(&self.file, "h5md", "/h5md")?;
        let object = attr_object("version", "group /h5md");
        h5md.new_attr::<i32>()
            .shape([2])
            .create("version")
            .and_then(|a| a.write_raw(&H5MD_VERSION[..]))
            .map_err(self.ctx.h5(object))?;
        let author = self.new_group(&h5md, "author", "/h5md/author")?;
        self.write_str_attr(&author, "group /h5md/author", "name", info.author)?;
        let creator = self.new_group(&h5md, "creator", "/h5md/creator")?;
        self.write_str_attr(&creator, "group /h5md/creator", "name", CREATOR_NAME)?;
        self.write_str_attr(
            &creator,
            "group /h5md/creator",
            "version",
            info.creator_version,
        )?;

        let params = self.new_group(&self.file, "parameters", "/parameters")?;
        let object = "dataset /parameters/config";
        let text = to_varlen(&self.ctx, object, info.config_text)?;
        let config = params
            .new_dataset_builder()
            .obj_track_times(false)
            .empty::<VarLenUnicode>()
            .create("config")
            .map_err(self.ctx.h5(object))?;
        config.write_scalar(&text).map_err(self.ctx.h5(object))?;
        self.write_str_attr(&config, object, "format", "toml")?;
        self.write_scalar_attr(&params, "group /parameters", "seed", &info.seed)?;
        Ok(())
    }

    /// The file's path.
    pub fn path(&self) -> &Path {
        &self.ctx.path
    }

    /// Sets `/h5md/author@email`.
    pub fn set_author_email(&self, email: &str) -> Result<()> {
        let author = self
            .file
            .group("/h5md/author")
            .map_err(self.ctx.h5("group /h5md/author"))?;
        self.write_str_attr(&author, "group /h5md/author", "email", email)
    }

    pub(crate) fn parameters(&self, name: &str) -> Result<Group> {
        check_name(
            &self.ctx,
            &attr_object(name, "group /parameters"),
            name,
            false,
        )?;
        self.file
            .group("/parameters")
            .map_err(self.ctx.h5("group /parameters"))
    }

    /// Adds the f64 attribute `name` to `/parameters` (each name can be set once).
    pub fn set_parameter_f64(&self, name: &str, v: f64) -> Result<()> {
        let params = self.parameters(name)?;
        self.write_scalar_attr(&params, "group /parameters", name, &v)
    }

    /// Adds the i64 attribute `name` to `/parameters` (each name can be set once).
    pub fn set_parameter_i64(&self, name: &str, v: i64) -> Result<()> {
        let params = self.parameters(name)?;
        self.write_scalar_attr(&params, "group /parameters", name, &v)
    }

    /// Adds the string attribute `name` to `/parameters` (each name can be set once).
    pub fn set_parameter_str(&self, name: &str, v: &str) -> Result<()> {
        let params = self.parameters(name)?;
        self.write_str_attr(&params, "group /parameters", name, v)
    }

    /// Creates `/particles/<group>` with a fixed periodic box of the given edge lengths (the
    /// dimension d is `edges.len()`, 2 or 3) and the requested time-dependent elements for
    /// `n_particles` particles. With at least one field, `box/edges` is a time-dependent element
    /// that gets the same edges with every frame, and all of them share one `step` and `time`
    /// (hard links; see "Layout" in the module docs); without fields it is a fixed dataset.
    pub fn add_particles(
        &self,
        group: &str,
        edges: &[f64],
        fields: ParticleFields,
        n_particles: usize,
    ) -> Result<ParticlesWriter> {
        let gpath = format!("/particles/{group}");
        let gobject = format!("group {gpath}");
        check_name(&self.ctx, &gobject, group, false)?;
        let d = edges.len();
        if d != 2 && d != 3 {
            return Err(self.ctx.input(
                format!("dataset {gpath}/box/edges"),
                format!("the box must have 2 or 3 edges, got {d}"),
            ));
        }
        if let Some(e) = edges.iter().find(|e| !(e.is_finite() && **e > 0.0)) {
            return Err(self.ctx.input(
                format!("dataset {gpath}/box/edges"),
                format!("box edges must be finite and positive, got {e}"),
            ));
        }
        if n_particles == 0 {
            return Err(self.ctx.input(gobject, "no particles"));
        }
        let particles = self.ensure_group(&self.file, "particles", "/particles")?;
        if particles.link_exists(group) {
            return Err(self.ctx.input(gobject, "already exists"));
        }
        let g = self.new_group(&particles, group, &gpath)?;

        let bpath = format!("{gpath}/box");
        let bobject = format!("group {bpath}");
        let bx = self.new_group(&g, "box", &bpath)?;
        self.write_scalar_attr(&bx, &bobject, "dimension", &(d as i32))?;
        let periodic = FixedAscii::<8>::from_ascii(BOUNDARY_PERIODIC).map_err(|e| {
            self.ctx
                .input(attr_object("boundary", &bobject), e.to_string())
        })?;
        bx.new_attr::<FixedAscii<8>>()
            .shape([d])
            .create("boundary")
            .and_then(|a| a.write_raw(&vec![periodic; d]))
            .map_err(self.ctx.h5(attr_object("boundary", &bobject)))?;

        // The first requested field owns `step` and `time`; the others and `box/edges` link to
        // them (all are sampled at the same frames).
        let row = [n_particles, d];
        let mut clock: Option<Series> = None;
        let mut element = |on: bool, name: &str, is_int: bool| -> Result<Option<Series>> {
            if !on {
                return Ok(None);
            }
            let path = format!("{gpath}/{name}");
            let series = if is_int {
                self.new_series::<i32>(&g, name, &path, &row, 1, clock.as_ref())?
            } else {
                self.new_series::<f64>(&g, name, &path, &row, 1, clock.as_ref())?
            };
            if clock.is_none() {
                clock = Some(series.shallow());
            }
            Ok(Some(series))
        };
        let position = element(fields.position, "position", false)?;
        let image = element(fields.image, "image", true)?;
        let velocity = element(fields.velocity, "velocity", false)?;
        let eobject = format!("dataset {bpath}/edges");
        let box_edges = match clock.as_ref() {
            // A time-dependent box (one row per frame, the same edges in every row): MDAnalysis
            // reads the box only from `box/edges/value` (see "Other tools" in the module docs).
            Some(c) => {
                let rows = OBSERVABLE_CHUNK.min(self.expected_rows.unwrap_or(usize::MAX));
                let epath = format!("{bpath}/edges");
                Some(self.new_series::<f64>(&bx, "edges", &epath, &[d], rows, Some(c))?)
            }
            // No frames will be written: the fixed box, a time-independent element.
            None => {
                bx.new_dataset_builder()
                    .obj_track_times(false)
                    .with_data(edges)
                    .create("edges")
                    .map_err(self.ctx.h5(eobject))?;
                None
            }
        };
        Ok(ParticlesWriter {
            ctx: self.ctx.clone(),
            group: gpath,
            n_particles,
            dimension: d,
            edges: edges.to_vec(),
            position,
            image,
            velocity,
            box_edges,
            angular_velocity: None,
        })
    }

    /// Adds the time-dependent element `angular_velocity` (f64, `(n, N, width)`: 3 components
    /// for spheres, the one out-of-plane component for disks) to a particles group made by
    /// [`Self::add_particles`] with at least one field, on their clock (hard links to their
    /// `step` and `time`). H5MD names no angular velocity element; this is haff's, in the
    /// layout of H5MD's `velocity`. Frames are added by
    /// [`ParticlesWriter::append_angular_velocity`].
    pub fn add_angular_velocity(
        &self,
        particles: &mut ParticlesWriter,
        width: usize,
    ) -> Result<()> {
        let path = format!("{}/angular_velocity", particles.group);
        let object = format!("dataset {path}/value");
        if particles.angular_velocity.is_some() {
            return Err(self.ctx.input(object, "already exists"));
        }
        if !(width == 1 || width == 3) {
            return Err(self.ctx.input(object, format!("width 1 or 3, got {width}")));
        }
        let clock = [&particles.position, &particles.image, &particles.velocity]
            .into_iter()
            .flatten()
            .next()
            .map(Series::shallow)
            .ok_or_else(|| {
                self.ctx
                    .input(object.clone(), "the group has no time-dependent field")
            })?;
        let g = self
            .file
            .group(&particles.group)
            .map_err(self.ctx.h5(format!("group {}", particles.group)))?;
        let series = self.new_series::<f64>(
            &g,
            "angular_velocity",
            &path,
            &[particles.n_particles, width],
            1,
            Some(&clock),
        )?;
        particles.angular_velocity = Some(series);
        Ok(())
    }

    /// Writes the time-independent per-particle elements of a mixture into
    /// `/particles/<group>` (created by [`Self::add_particles`]): H5MD's own `species`
    /// (Integer, shape (N,): the species index of each particle, in the order of the
    /// parameter `species_names`) and `mass` (Float, (N,), units of `m`), and haff's
    /// `diameter` (Float, (N,), units of `sigma`; H5MD has no element for it). Each is a
    /// plain dataset, H5MD's form of a time-independent element.
    pub fn add_particle_constants(
        &self,
        group: &str,
        species: &[i32],
        mass: &[f64],
        diameter: &[f64],
    ) -> Result<()> {
        let gpath = format!("/particles/{group}");
        let g = self
            .file
            .group(&gpath)
            .map_err(self.ctx.h5(format!("group {gpath}")))?;
        if species.len() != mass.len() || mass.len() != diameter.len() {
            return Err(self.ctx.input(
                format!("group {gpath}"),
                format!(
                    "species, mass and diameter of different lengths ({}, {}, {})",
                    species.len(),
                    mass.len(),
                    diameter.len()
                ),
            ));
        }
        g.new_dataset_builder()
            .obj_track_times(false)
            .with_data(species)
            .create("species")
            .map_err(self.ctx.h5(format!("dataset {gpath}/species")))?;
        for (name, data) in [("mass", mass), ("diameter", diameter)] {
            g.new_dataset_builder()
                .obj_track_times(false)
                .with_data(data)
                .create(name)
                .map_err(self.ctx.h5(format!("dataset {gpath}/{name}")))?;
        }
        Ok(())
    }

    /// Creates the scalar observable `/observables/<name>` (value shape (n,)). `name` may contain
    /// '/' to nest it in groups. `reduced_unit`, if given, is written to the value dataset's
    /// attribute [`REDUCED_UNIT_ATTR`] (see "Units" in the module docs).
    pub fn add_scalar_observable(
        &self,
        name: &str,
        reduced_unit: Option<&str>,
    ) -> Result<ObservableWriter> {
        self.add_observable(name, None, reduced_unit)
    }

    /// Creates the vector observable `/observables/<name>` of `width` components (value shape
    /// (n, width)). `name` may contain '/' to nest it in groups. `reduced_unit` as for
    /// [`Self::add_scalar_observable`].
    pub fn add_vector_observable(
        &self,
        name: &str,
        width: usize,
        reduced_unit: Option<&str>,
    ) -> Result<ObservableWriter> {
        self.add_observable(name, Some(width), reduced_unit)
    }

    pub(crate) fn add_observable(
        &self,
        name: &str,
        width: Option<usize>,
        reduced_unit: Option<&str>,
    ) -> Result<ObservableWriter> {
        self.add_series("observables", name, width, reduced_unit)
    }

    /// Creates the time-dependent element `/<root>/<name>` of `width` components per sample
    /// (value shape (n, width)), in a root group of the application's own beside `h5md`,
    /// `particles`, `observables` and `parameters` (see "Application groups" in the module docs).
    /// `root` is one group name (no '/'), not `h5md`, `particles` or `parameters`
    /// ("observables" is what [`Self::add_vector_observable`] uses); `name` may contain '/' to
    /// nest it in groups. `reduced_unit` as for [`Self::add_scalar_observable`]. The returned
    /// writer appends like an observable's ([`Sample::observable`]).
    pub fn add_vector_series(
        &self,
        root: &str,
        name: &str,
        width: usize,
        reduced_unit: Option<&str>,
    ) -> Result<ObservableWriter> {
        self.add_series(root, name, Some(width), reduced_unit)
    }

    /// Creates `/<root>/<name>`, a scalar element (`width` None) or a vector one.
    pub(crate) fn add_series(
        &self,
        root: &str,
        name: &str,
        width: Option<usize>,
        reduced_unit: Option<&str>,
    ) -> Result<ObservableWriter> {
        let root_path = format!("/{root}");
        check_name(&self.ctx, &format!("group {root_path}"), root, false)?;
        if RESERVED_ROOTS.contains(&root) {
            return Err(self.ctx.input(
                format!("group {root_path}"),
                format!("{root:?} is an H5MD group of its own layout, not one for time series"),
            ));
        }
        let path = format!("{root_path}/{name}");
        let object = format!("group {path}");
        check_name(&self.ctx, &object, name, true)?;
        if width == Some(0) {
            return Err(self
                .ctx
                .input(object, "a vector observable needs width >= 1"));
        }
        let mut parent = self.ensure_group(&self.file, root, &root_path)?;
        let mut parent_path = root_path;
        let parts: Vec<&str> = name.split('/').collect();
        let (leaf, dirs) = parts
            .split_last()
            .ok_or_else(|| self.ctx.input(&object, "empty name"))?;
        for dir in dirs {
            parent_path = format!("{parent_path}/{dir}");
            parent = self.ensure_group(&parent, dir, &parent_path)?;
            if parent.link_exists("value") {
                return Err(self.ctx.input(
                    &object,
                    format!("{parent_path} is an observable, it cannot contain another"),
                ));
            }
        }
        if parent.link_exists(leaf) {
            return Err(self.ctx.input(object, "already exists"));
        }
        let row: Vec<usize> = width.into_iter().collect();
        let rows = observable_chunk_rows(row.iter().product())
            .min(self.expected_rows.unwrap_or(usize::MAX));
        let series = self.new_series::<f64>(&parent, leaf, &path, &row, rows, None)?;
        if let Some(unit) = reduced_unit {
            series.set_reduced_unit(&self.ctx, false, unit)?;
        }
        Ok(ObservableWriter {
            ctx: self.ctx.clone(),
            series,
            width: width.unwrap_or(1),
        })
    }

    /// Says how many samples each observable created after this call will hold (a file
    /// written in one pass knows it): their chunks are then no longer than that, so a short
    /// run's file is not mostly empty chunk space (a 60-sample trajectory took 340 KB in
    /// 1024-row chunks). Appending more rows still works (the datasets stay extendible).
    pub fn expect_rows(&mut self, rows: usize) {
        self.expected_rows = Some(rows.max(1));
    }

    /// Starts one sample at (`step`, `time`): append to several series, then
    /// [`flush`](Sample::flush) once.
    pub fn sample(&self, step: i64, time: f64) -> Sample<'_> {
        Sample {
            writer: self,
            step,
            time,
        }
    }

    /// Flushes the whole file to disk (`H5Fflush`).
    pub fn flush(&self) -> Result<()> {
        self.file.flush().map_err(self.ctx.h5("file (flush)"))
    }

    /// Flushes and releases the writer. The file closes once the appenders are dropped too.
    pub fn finish(self) -> Result<()> {
        self.flush()
    }

    // -- helpers --

    /// Creates the group `name` in `parent`, without time stamps. `full` is its absolute path
    /// (for errors).
    pub(crate) fn new_group(&self, parent: &Group, name: &str, full: &str) -> Result<Group> {
        parent
            .create_group_builder()
            .obj_track_times(false)
            .create_intermediate_group(false)
            .create(name)
            .map_err(self.ctx.h5(format!("group {full}")))
    }

    pub(crate) fn ensure_group(&self, parent: &Group, name: &str, full: &str) -> Result<Group> {
        if parent.link_exists(name) {
            let kind = parent
                .loc_type_by_name(name)
                .map_err(self.ctx.h5(format!("group {full}")))?;
            if kind != LocationType::Group {
                return Err(self
                    .ctx
                    .input(format!("group {full}"), "exists and is not a group"));
            }
            parent
                .group(name)
                .map_err(self.ctx.h5(format!("group {full}")))
        } else {
            self.new_group(parent, name, full)
        }
    }

    pub(crate) fn check_new_attr(&self, loc: &Location, owner: &str, name: &str) -> Result<()> {
        let names = loc.attr_names().map_err(self.ctx.h5(owner.to_owned()))?;
        if names.iter().any(|n| n == name) {
            return Err(self.ctx.input(attr_object(name, owner), "is already set"));
        }
        Ok(())
    }

    pub(crate) fn write_str_attr(
        &self,
        loc: &Location,
        owner: &str,
        name: &str,
        value: &str,
    ) -> Result<()> {
        let object = attr_object(name, owner);
        let v = to_varlen(&self.ctx, &object, value)?;
        self.check_new_attr(loc, owner, name)?;
        loc.new_attr::<VarLenUnicode>()
            .create(name)
            .and_then(|a| a.write_scalar(&v))
            .map_err(self.ctx.h5(object))
    }

    pub(crate) fn write_scalar_attr<T: H5Type>(
        &self,
        loc: &Location,
        owner: &str,
        name: &str,
        value: &T,
    ) -> Result<()> {
        self.check_new_attr(loc, owner, name)?;
        loc.new_attr::<T>()
            .create(name)
            .and_then(|a| a.write_scalar(value))
            .map_err(self.ctx.h5(attr_object(name, owner)))
    }

    /// An extendible dataset of `T`, shape (0, row...), max (unlimited, row...).
    pub(crate) fn new_extendible<T: H5Type>(
        &self,
        g: &Group,
        name: &str,
        full: &str,
        row: &[usize],
        chunk_rows: usize,
    ) -> Result<Dataset> {
        let mut extents = vec![Extent::resizable(0)];
        extents.extend(row.iter().map(|&n| Extent::fixed(n)));
        let mut chunk = vec![chunk_rows];
        chunk.extend_from_slice(row);
        g.new_dataset_builder()
            .obj_track_times(false)
            .chunk(chunk)
            .empty::<T>()
            .shape(SimpleExtents::from_vec(extents))
            .create(name)
            .map_err(self.ctx.h5(format!("dataset {full}")))
    }

    /// A time-dependent element `full` (group `name` in `parent`) with value rows of shape `row`.
    /// With a `clock`, its `step` and `time` are hard links to the clock's datasets (H5MD: elements
    /// sampled at equal times may share them, and `image` and `box/edges` must share those of
    /// `position`); the clock's appends then write them, this series' appends only its values.
    pub(crate) fn new_series<T: H5Type>(
        &self,
        parent: &Group,
        name: &str,
        full: &str,
        row: &[usize],
        value_chunk_rows: usize,
        clock: Option<&Series>,
    ) -> Result<Series> {
        let g = self.new_group(parent, name, full)?;
        let (step, time) = match clock {
            None => {
                let scalar_rows = OBSERVABLE_CHUNK.min(self.expected_rows.unwrap_or(usize::MAX));
                (
                    self.new_extendible::<i64>(
                        &g,
                        "step",
                        &format!("{full}/step"),
                        &[],
                        scalar_rows,
                    )?,
                    self.new_extendible::<f64>(
                        &g,
                        "time",
                        &format!("{full}/time"),
                        &[],
                        scalar_rows,
                    )?,
                )
            }
            Some(c) => {
                let link = |what: &str| -> Result<Dataset> {
                    let object = format!("dataset {full}/{what} (hard link to {}/{what})", c.path);
                    g.link_hard(&format!("{}/{what}", c.path), what)
                        .and_then(|()| g.dataset(what))
                        .map_err(self.ctx.h5(object))
                };
                (link("step")?, link("time")?)
            }
        };
        let value =
            self.new_extendible::<T>(&g, "value", &format!("{full}/value"), row, value_chunk_rows)?;
        Ok(Series {
            path: full.to_owned(),
            step,
            time,
            value,
            row: row.to_vec(),
            len: 0,
            last: None,
            owns_clock: clock.is_none(),
        })
    }
}
