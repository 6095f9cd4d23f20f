//! HDF5 output in the [H5MD 1.1](https://www.nongnu.org/h5md/h5md.html) layout: writing a run
//! incrementally ([`H5mdWriter`]) and reading it back for analysis ([`H5mdReader`]).
//!
//! # Layout
//!
//! ```text
//! /h5md                        attr version: int32 [1, 1]
//!   /author                    attr name: string (attr email: string, optional)
//!   /creator                   attr name = "haff", attr version: string (e.g. "0.1.0 (git 1a2b3c4)")
//! /parameters                  attr seed: uint64, plus caller attributes (f64, i64, string)
//!   config                     scalar variable-length UTF-8 string: the scene's TOML; attr format = "toml"
//! /particles/<group>           one group per particle set (haff uses "all")
//!   /box                       attr dimension: int32 scalar d; attr boundary: d fixed-length strings "periodic"
//!     /edges                   time-dependent element: value f64 (n, d), the fixed box lengths
//!                              once per frame; step, time: hard links to the clock's (below)
//!   /position                  time-dependent element (optional): step int64 (n,), time f64 (n,),
//!                              value f64 (n, N, d): positions folded into the box
//!   /image                     time-dependent element (optional): value int32 (n, N, d): periodic
//!                              images, unwrapped position = position + image * edges (H5MD)
//!   /velocity                  time-dependent element (optional): value f64 (n, N, d)
//! /observables/<name>          time-dependent element: step int64 (n,), time f64 (n,),
//!                              value f64 (n,) for a scalar, (n, w) for a vector observable
//!                              (names may contain '/': "msd/tagged" is /observables/msd/tagged)
//! /<root>/<name>               application group (optional): time-dependent elements as in
//!                              /observables, e.g. /speed_histogram/counts
//! ```
//!
//! A particles group has one clock: the first field written (position, else image, else
//! velocity) owns `step` and `time`, and the other fields and `box/edges` hold hard links to
//! them (H5MD 1.1 requires the links for `image` and for a time-dependent box, and allows them
//! for any elements sampled at equal times). A group created without fields has no frames and
//! keeps the time-independent form, `box/edges` f64 (d,); [`H5mdReader::box_edges`] reads both
//! forms (files written before the per-frame box have the fixed one). Each observable has its
//! own `step` and `time`. Within one element `step` and `time` are non-decreasing; the writer
//! enforces it.
//!
//! # Application groups
//!
//! H5MD 1.1 lets a file hold groups of the application's own beside `h5md`, `particles`,
//! `observables` and `parameters`. [`H5mdWriter::add_vector_series`] writes time-dependent
//! elements (step, time, value, the layout of an observable) into such a root group, and
//! [`H5mdReader::series`] / [`H5mdReader::series_names`] read them back (the observable calls
//! are these with the root "observables"). haff uses it for data that is not one sample per
//! output time, e.g. the end-of-run speed histogram `/speed_histogram/{edges,counts,overflow,
//! power_sums}` (one row each): in `/observables` it would stop MDAnalysis ("Other tools"),
//! which reads every observable at every frame.
//!
//! # Units
//!
//! haff works in reduced units: particle diameter σ = 1, particle mass m = 1, initial granular
//! temperature T(0) = 1 and k_B = 1, so lengths are in σ, times in σ·sqrt(m/T(0)) and
//! velocities in sqrt(T(0)/m). The numbers are the caller's: this module stores what it is
//! given.
//!
//! H5MD's units module (<https://www.nongnu.org/h5md/modules/units.html>) defines the attribute
//! `unit` as a string of the symbols of a unit system, and defines one system, "SI" ("nm",
//! "ps", "nm ps-1"); datasets "may carry" it, so it is optional. A length in σ has no SI value
//! (σ is any grain's diameter), so no true `unit` string exists for it and haff writes none,
//! nor declares the units module. The reduced unit of a dataset is stated instead in the string
//! attribute [`REDUCED_UNIT_ATTR`] (`reduced_unit`), an application attribute that H5MD allows:
//! [`ParticlesWriter::set_reduced_unit`] for positions ("sigma"), velocities ("sqrt(T(0)/m)"),
//! the box ("sigma") and the frames' time ("sigma sqrt(m/T(0))"), and the `reduced_unit`
//! argument of [`H5mdWriter::add_scalar_observable`] for observables.
//!
//! # Other tools
//!
//! MDAnalysis' H5MD reader (`MDAnalysis.coordinates.H5MD`, version 2.11.0, checked by the test
//! `tests/interop_e2e.rs`) opens haff's 3D files with `convert_units=False`, the call the
//! README gives ("Opening the files in other tools"). What its source requires, by line of
//! `MDAnalysis/coordinates/H5MD.py` 2.11.0:
//! - `box@dimension` = 3 (457–460): 2D files are refused; the README gives an h5py recipe.
//! - `box/edges/value[frame]` (688–689): the box must be time-dependent, hence one row per frame.
//! - units: a `unit` attribute must be one of its tables' SI strings or absent (517–583), and with
//!   the default `convert_units=True` absent units are an error (585–603), starting with the
//!   time's; no reduced unit is in the tables (349–388). So no honest file opens without the flag.
//! - `parse_n_atoms` looks only in `/particles/trajectory` (613–625): haff's group is `all`, so the
//!   call passes `topology_format="MINIMAL"` and `n_atoms`; `.h5` is no extension it maps to H5MD,
//!   so it passes `format="H5MD"`.
//! - every `/observables/<key>[/<subkey>]/value` is read at the frame's index (716–739): an
//!   observable with fewer samples than there are frames stops the reader with an `IndexError`,
//!   and `ts.data` holds observable sample k at frame k (the same time only with
//!   `every_samples = 1`). Other root groups (e.g. `/speed_histogram`) it does not read
//!   ("Application groups"; the test's file has the histogram).
//!
//! # Writing: chunks, flushing and crash safety
//!
//! All time series have an unlimited first dimension and grow by one sample per append; they are
//! chunked by [`OBSERVABLE_CHUNK`] samples for observables and by one frame for particle data.
//! [`H5mdWriter::flush`] (or [`Sample::flush`], which appends one sample to several series and
//! then flushes once) writes everything to disk with `H5Fflush`: a run killed afterwards leaves a
//! file that [`H5mdReader`] opens with every sample up to that flush. The file uses HDF5's default
//! (earliest) format, whose superblock has no "open for writing" flag, so such a file needs no
//! `h5clear`. Appends after the last flush may or may not have reached the disk.
//!
//! # Byte reproducibility
//!
//! HDF5 stores creation/modification times in object headers by default. The writer turns that
//! off for the root group (file creation property list), for every group and every dataset it
//! creates (`H5Pset_obj_track_times(.., false)` through hdf5-metno's `obj_track_times(false)`
//! builders), so the same sequence of calls gives byte-identical files.
//!
//! # Errors
//!
//! Every [`H5mdError`] names the file and the HDF5 object involved, e.g.
//! `runs/x/traj_000.h5: dataset /observables/temperature/value: ...`.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use hdf5::types::{FixedAscii, FixedUnicode, IntSize, TypeDescriptor, VarLenAscii, VarLenUnicode};
use hdf5::{
    Attribute, Container, Dataset, Extent, File, Group, H5Type, Hyperslab, Location, LocationType,
    SimpleExtents, SliceOrIndex,
};

/// The H5MD version written to `/h5md@version`.
pub const H5MD_VERSION: [i32; 2] = [1, 1];
/// The creator name written to `/h5md/creator@name`.
pub const CREATOR_NAME: &str = "haff";
/// Chunk length (samples) of observable datasets and of the `step`/`time` datasets of particle
/// data; a wide observable gets fewer samples per chunk ([`observable_chunk_rows`]).
pub const OBSERVABLE_CHUNK: usize = 1024;

/// Largest chunk of an observable's values, bytes: HDF5 holds a whole chunk in memory while a
/// sample is written into it and writes whole chunks, so a chunk of 1024 samples of a
/// 20000-wide vector (164 MB) made a 51-sample file of 164 MB.
pub const OBSERVABLE_CHUNK_BYTES: usize = 1 << 20;

/// Samples per chunk of an observable `width` numbers wide: [`OBSERVABLE_CHUNK`], or fewer so
/// that a chunk stays within [`OBSERVABLE_CHUNK_BYTES`] (at least one sample).
pub fn observable_chunk_rows(width: usize) -> usize {
    (OBSERVABLE_CHUNK_BYTES / (8 * width.max(1))).clamp(1, OBSERVABLE_CHUNK)
}
/// Root groups [`H5mdWriter::add_vector_series`] refuses: H5MD defines their contents otherwise.
const RESERVED_ROOTS: [&str; 3] = ["h5md", "particles", "parameters"];
/// Boundary condition written for every box axis.
pub const BOUNDARY_PERIODIC: &str = "periodic";
/// The attribute that states a dataset's reduced unit (see "Units" in the module docs). haff
/// writes no H5MD `unit` attribute: that one takes SI unit strings.
pub const REDUCED_UNIT_ATTR: &str = "reduced_unit";

/// Errors of H5MD writing and reading. Every message starts with the file path, and names the
/// HDF5 object (group, dataset or attribute path) involved.
#[derive(Debug, thiserror::Error)]
pub enum H5mdError {
    /// [`H5mdWriter::create`] refuses to overwrite an existing path.
    #[error("{}: already exists; refusing to overwrite it", .path.display())]
    AlreadyExists {
        /// The file.
        path: PathBuf,
    },
    /// A file system error (e.g. the file to open does not exist).
    #[error("{}: {error}", .path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The cause.
        error: std::io::Error,
    },
    /// The file exists but is no HDF5 file.
    #[error("{}: not an HDF5 file (no HDF5 signature found)", .path.display())]
    NotHdf5 {
        /// The file.
        path: PathBuf,
    },
    /// A group, dataset or attribute that should be there is missing.
    #[error("{}: {object}: not found", .path.display())]
    NotFound {
        /// The file.
        path: PathBuf,
        /// The missing object, e.g. "dataset /observables/temperature/value".
        object: String,
    },
    /// The file's content does not follow the expected layout (wrong type, shape, version,
    /// inconsistent lengths of a truncated file, ...).
    #[error("{}: {object}: {reason}", .path.display())]
    Format {
        /// The file.
        path: PathBuf,
        /// The object, e.g. "attribute version of group /h5md".
        object: String,
        /// What is wrong with it.
        reason: String,
    },
    /// The caller passed something the layout cannot take (wrong length, bad name, time going
    /// backwards, ...). Nothing was written.
    #[error("{}: {object}: invalid input: {reason}", .path.display())]
    InvalidInput {
        /// The file.
        path: PathBuf,
        /// The object the input was meant for.
        object: String,
        /// What is wrong with the input.
        reason: String,
    },
    /// The HDF5 library failed.
    #[error("{}: {object}: {error}", .path.display())]
    Hdf5 {
        /// The file.
        path: PathBuf,
        /// The object being created, written or read (or "file (open)" etc.).
        object: String,
        /// The library's error.
        error: hdf5::Error,
    },
}

impl H5mdError {
    /// The file the error is about.
    pub fn path(&self) -> &Path {
        match self {
            Self::AlreadyExists { path }
            | Self::Io { path, .. }
            | Self::NotHdf5 { path }
            | Self::NotFound { path, .. }
            | Self::Format { path, .. }
            | Self::InvalidInput { path, .. }
            | Self::Hdf5 { path, .. } => path,
        }
    }

    /// The HDF5 object the error is about, if any.
    pub fn object(&self) -> Option<&str> {
        match self {
            Self::NotFound { object, .. }
            | Self::Format { object, .. }
            | Self::InvalidInput { object, .. }
            | Self::Hdf5 { object, .. } => Some(object),
            _ => None,
        }
    }
}

type Result<T> = std::result::Result<T, H5mdError>;

/// The file path, shared by a writer and its appenders, used to build errors.
#[derive(Clone, Debug)]
struct Ctx {
    path: Arc<Path>,
}

impl Ctx {
    fn new(path: &Path) -> Self {
        Self {
            path: Arc::from(path),
        }
    }

    fn path(&self) -> PathBuf {
        self.path.to_path_buf()
    }

    fn h5(&self, object: impl Into<String>) -> impl FnOnce(hdf5::Error) -> H5mdError + '_ {
        let object = object.into();
        move |error| H5mdError::Hdf5 {
            path: self.path(),
            object,
            error,
        }
    }

    fn format(&self, object: impl Into<String>, reason: impl Into<String>) -> H5mdError {
        H5mdError::Format {
            path: self.path(),
            object: object.into(),
            reason: reason.into(),
        }
    }

    fn input(&self, object: impl Into<String>, reason: impl Into<String>) -> H5mdError {
        H5mdError::InvalidInput {
            path: self.path(),
            object: object.into(),
            reason: reason.into(),
        }
    }

    fn not_found(&self, object: impl Into<String>) -> H5mdError {
        H5mdError::NotFound {
            path: self.path(),
            object: object.into(),
        }
    }
}

fn attr_object(name: &str, owner: &str) -> String {
    format!("attribute {name} of {owner}")
}

/// Checks a name given for a group or an observable: '/'-separated, non-empty components that
/// are not "." or "..".
fn check_name(ctx: &Ctx, object: &str, name: &str, allow_slash: bool) -> Result<()> {
    if name.is_empty() {
        return Err(ctx.input(object, "empty name"));
    }
    if name.contains('\0') {
        return Err(ctx.input(object, "name contains a NUL byte"));
    }
    if !allow_slash && name.contains('/') {
        return Err(ctx.input(object, format!("name {name:?} must not contain '/'")));
    }
    if name
        .split('/')
        .any(|part| part.is_empty() || part == "." || part == "..")
    {
        return Err(ctx.input(
            object,
            format!("name {name:?} has an empty, \".\" or \"..\" component"),
        ));
    }
    Ok(())
}

fn to_varlen(ctx: &Ctx, object: &str, value: &str) -> Result<VarLenUnicode> {
    value
        .parse::<VarLenUnicode>()
        .map_err(|e| ctx.input(object, format!("string cannot be stored: {e}")))
}

// ---------------------------------------------------------------------------------------------
// Writing
// ---------------------------------------------------------------------------------------------

/// What [`H5mdWriter::create`] writes into `/h5md` and `/parameters`.
#[derive(Clone, Copy, Debug)]
pub struct RunInfo<'a> {
    /// `/h5md/author@name`.
    pub author: &'a str,
    /// `/h5md/creator@version`, e.g. "0.1.0 (git 1a2b3c4)".
    pub creator_version: &'a str,
    /// The scene's full config text (TOML), stored as `/parameters/config`.
    pub config_text: &'a str,
    /// The run's seed, `/parameters@seed`.
    pub seed: u64,
}

/// Which time-dependent elements a particles group gets.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct ParticleFields {
    /// `position`: f64 (n, N, d), positions folded into the box.
    pub position: bool,
    /// `image`: int32 (n, N, d), periodic image counts (unwrapped = position + image * edges).
    pub image: bool,
    /// `velocity`: f64 (n, N, d).
    pub velocity: bool,
}

impl ParticleFields {
    /// All three fields.
    pub const ALL: Self = Self {
        position: true,
        image: true,
        velocity: true,
    };
}

/// Writes one H5MD file. Created with [`H5mdWriter::create`]; the file is closed when the writer
/// and every appender made from it are dropped.
#[derive(Debug)]
pub struct H5mdWriter {
    file: File,
    ctx: Ctx,
    /// Samples the caller will write per observable, if known ([`H5mdWriter::expect_rows`]).
    expected_rows: Option<usize>,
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

    fn write_header(&self, info: &RunInfo) -> Result<()> {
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

    fn parameters(&self, name: &str) -> Result<Group> {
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
        })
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

    fn add_observable(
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
    fn add_series(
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
    fn new_group(&self, parent: &Group, name: &str, full: &str) -> Result<Group> {
        parent
            .create_group_builder()
            .obj_track_times(false)
            .create_intermediate_group(false)
            .create(name)
            .map_err(self.ctx.h5(format!("group {full}")))
    }

    fn ensure_group(&self, parent: &Group, name: &str, full: &str) -> Result<Group> {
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

    fn check_new_attr(&self, loc: &Location, owner: &str, name: &str) -> Result<()> {
        let names = loc.attr_names().map_err(self.ctx.h5(owner.to_owned()))?;
        if names.iter().any(|n| n == name) {
            return Err(self.ctx.input(attr_object(name, owner), "is already set"));
        }
        Ok(())
    }

    fn write_str_attr(&self, loc: &Location, owner: &str, name: &str, value: &str) -> Result<()> {
        let object = attr_object(name, owner);
        let v = to_varlen(&self.ctx, &object, value)?;
        self.check_new_attr(loc, owner, name)?;
        loc.new_attr::<VarLenUnicode>()
            .create(name)
            .and_then(|a| a.write_scalar(&v))
            .map_err(self.ctx.h5(object))
    }

    fn write_scalar_attr<T: H5Type>(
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
    fn new_extendible<T: H5Type>(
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
    fn new_series<T: H5Type>(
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

/// One time-dependent element being written.
#[derive(Debug)]
struct Series {
    /// Absolute path of the element group.
    path: String,
    step: Dataset,
    time: Dataset,
    value: Dataset,
    /// Shape of one sample of `value`.
    row: Vec<usize>,
    len: usize,
    last: Option<(i64, f64)>,
    /// False when `step` and `time` are hard links to another series' (its clock), which
    /// writes them: this series' appends write only `value` (and check the same order rules).
    owns_clock: bool,
}

impl Series {
    fn row_len(&self) -> usize {
        self.row.iter().product()
    }

    /// Sets the attribute [`REDUCED_UNIT_ATTR`] of the `value` dataset (`of_time`: of `time`).
    fn set_reduced_unit(&self, ctx: &Ctx, of_time: bool, text: &str) -> Result<()> {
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
    fn check(&self, ctx: &Ctx, step: i64, time: f64, row_len: usize) -> Result<()> {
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
    fn append<T: H5Type + Copy>(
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
    fn append_block(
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
    fn shallow(&self) -> Series {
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

    fn write_block(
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

    fn write_at<T: H5Type + Copy>(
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
fn write_row<T: H5Type + Copy>(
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
fn write_block_rows<const W: usize>(ds: &Dataset, n: usize, data: &[f64]) -> hdf5::Result<()> {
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
fn write_frame<T: H5Type + Copy, const D: usize>(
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
    ctx: Ctx,
    series: Series,
    width: usize,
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
    ctx: Ctx,
    /// e.g. "/particles/all".
    group: String,
    n_particles: usize,
    dimension: usize,
    /// The fixed box, appended to `box_edges` with every frame.
    edges: Vec<f64>,
    position: Option<Series>,
    image: Option<Series>,
    velocity: Option<Series>,
    /// `box/edges` as a time-dependent element (present whenever a field is).
    box_edges: Option<Series>,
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
    writer: &'w H5mdWriter,
    step: i64,
    time: f64,
}

impl Sample<'_> {
    fn same_file(&self, ctx: &Ctx, object: &str) -> Result<()> {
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

// ---------------------------------------------------------------------------------------------
// Reading
// ---------------------------------------------------------------------------------------------

/// One observable read back: `value` holds `len() * width` numbers, sample-major.
#[derive(Clone, Debug, PartialEq)]
pub struct TimeSeries {
    /// Step of each sample.
    pub step: Vec<i64>,
    /// Time of each sample.
    pub time: Vec<f64>,
    /// The values, `width` per sample.
    pub value: Vec<f64>,
    /// Values per sample: 1 for a scalar observable (value shape (n,)), w for shape (n, w).
    pub width: usize,
}

impl TimeSeries {
    /// Number of samples.
    pub fn len(&self) -> usize {
        self.step.len()
    }

    /// True if there are no samples.
    pub fn is_empty(&self) -> bool {
        self.step.is_empty()
    }

    /// The values of sample `i`.
    pub fn row(&self, i: usize) -> &[f64] {
        &self.value[i * self.width..(i + 1) * self.width]
    }
}

/// Particle data of one field read back: `value` holds `len() * n_particles * dimension`
/// numbers, frame-major then particle-major (shape (n, N, d) flattened).
#[derive(Clone, Debug, PartialEq)]
pub struct Frames<T> {
    /// Step of each frame.
    pub step: Vec<i64>,
    /// Time of each frame.
    pub time: Vec<f64>,
    /// The values, `n_particles * dimension` per frame.
    pub value: Vec<T>,
    /// Number of particles N.
    pub n_particles: usize,
    /// Space dimension d.
    pub dimension: usize,
}

impl<T> Frames<T> {
    /// Number of frames.
    pub fn len(&self) -> usize {
        self.step.len()
    }

    /// True if there are no frames.
    pub fn is_empty(&self) -> bool {
        self.step.is_empty()
    }

    /// Shape (n, N, d) of the value dataset.
    pub fn shape(&self) -> [usize; 3] {
        [self.len(), self.n_particles, self.dimension]
    }

    /// Frame `i`, N·d values.
    pub fn frame(&self, i: usize) -> &[T] {
        let m = self.n_particles * self.dimension;
        &self.value[i * m..(i + 1) * m]
    }
}

/// Reads an H5MD file (read-only).
#[derive(Debug)]
pub struct H5mdReader {
    file: File,
    ctx: Ctx,
}

const HDF5_SIGNATURE: &[u8; 8] = b"\x89HDF\r\n\x1a\n";

/// Looks for the HDF5 signature at offset 0, 512, 1024, 2048, ... like `H5Fis_hdf5`.
fn has_hdf5_signature(path: &Path) -> std::io::Result<bool> {
    use std::io::{Read, Seek, SeekFrom};
    let mut f = std::fs::File::open(path)?;
    let size = f.metadata()?.len();
    let mut offset = 0u64;
    while offset + 8 <= size {
        let mut buf = [0u8; 8];
        f.seek(SeekFrom::Start(offset))?;
        f.read_exact(&mut buf)?;
        if &buf == HDF5_SIGNATURE {
            return Ok(true);
        }
        offset = if offset == 0 { 512 } else { offset * 2 };
    }
    Ok(false)
}

impl H5mdReader {
    /// Opens `path` read-only and checks that `/h5md@version` is [1, x].
    pub fn open(path: &Path) -> Result<Self> {
        let io = |error| H5mdError::Io {
            path: path.to_path_buf(),
            error,
        };
        let meta = std::fs::metadata(path).map_err(io)?;
        if !meta.is_file() {
            return Err(io(std::io::Error::other("not a regular file")));
        }
        if !has_hdf5_signature(path).map_err(io)? {
            return Err(H5mdError::NotHdf5 {
                path: path.to_path_buf(),
            });
        }
        let ctx = Ctx::new(path);
        let file = File::open(path).map_err(ctx.h5("file (open)"))?;
        let reader = Self { file, ctx };
        let version = reader.version()?;
        if version[0] != 1 {
            return Err(reader.ctx.format(
                attr_object("version", "group /h5md"),
                format!(
                    "unsupported H5MD version {}.{} (expected 1.x)",
                    version[0], version[1]
                ),
            ));
        }
        Ok(reader)
    }

    /// The file's path.
    pub fn path(&self) -> &Path {
        &self.ctx.path
    }

    /// `/h5md@version`.
    pub fn version(&self) -> Result<[i32; 2]> {
        let h5md = self.group("/h5md")?;
        let object = attr_object("version", "group /h5md");
        let attr = self.attr(&h5md, "group /h5md", "version")?;
        self.expect_int(&attr, &object)?;
        let v = attr.read_raw::<i32>().map_err(self.ctx.h5(&object))?;
        match v[..] {
            [major, minor] if attr.ndim() == 1 => Ok([major, minor]),
            _ => Err(self
                .ctx
                .format(object, format!("expected 2 integers, found {v:?}"))),
        }
    }

    /// `/h5md/author@name`.
    pub fn author(&self) -> Result<String> {
        self.str_attr("/h5md/author", "name")
    }

    /// `/h5md/creator@name`.
    pub fn creator_name(&self) -> Result<String> {
        self.str_attr("/h5md/creator", "name")
    }

    /// `/h5md/creator@version`.
    pub fn creator_version(&self) -> Result<String> {
        self.str_attr("/h5md/creator", "version")
    }

    /// The scene's config text, `/parameters/config`.
    pub fn config_text(&self) -> Result<String> {
        let object = "dataset /parameters/config";
        let ds = self.dataset("/parameters/config")?;
        if !ds.is_scalar() {
            return Err(self.ctx.format(object, "expected a scalar string dataset"));
        }
        let mut v = self.read_strings(&ds, object)?;
        v.pop()
            .ok_or_else(|| self.ctx.format(object, "expected a scalar string dataset"))
    }

    /// `/parameters@seed`.
    pub fn seed(&self) -> Result<u64> {
        let g = self.group("/parameters")?;
        let object = attr_object("seed", "group /parameters");
        let attr = self.attr(&g, "group /parameters", "seed")?;
        match self.descriptor(&attr, &object)? {
            TypeDescriptor::Unsigned(_) if attr.is_scalar() => {
                attr.read_scalar::<u64>().map_err(self.ctx.h5(object))
            }
            td => Err(self.ctx.format(
                object,
                format!("expected a scalar unsigned integer, found {td}"),
            )),
        }
    }

    /// Names of the attributes of `/parameters` (including "seed").
    pub fn parameter_names(&self) -> Result<Vec<String>> {
        let g = self.group("/parameters")?;
        let mut names = g.attr_names().map_err(self.ctx.h5("group /parameters"))?;
        names.sort();
        Ok(names)
    }

    /// The f64 attribute `name` of `/parameters`.
    pub fn parameter_f64(&self, name: &str) -> Result<f64> {
        let g = self.group("/parameters")?;
        let object = attr_object(name, "group /parameters");
        let attr = self.attr(&g, "group /parameters", name)?;
        match self.descriptor(&attr, &object)? {
            TypeDescriptor::Float(_) if attr.is_scalar() => {
                attr.read_scalar::<f64>().map_err(self.ctx.h5(object))
            }
            td => Err(self
                .ctx
                .format(object, format!("expected a scalar float, found {td}"))),
        }
    }

    /// The integer attribute `name` of `/parameters`.
    pub fn parameter_i64(&self, name: &str) -> Result<i64> {
        let g = self.group("/parameters")?;
        let object = attr_object(name, "group /parameters");
        let attr = self.attr(&g, "group /parameters", name)?;
        match self.descriptor(&attr, &object)? {
            TypeDescriptor::Integer(_) if attr.is_scalar() => {
                attr.read_scalar::<i64>().map_err(self.ctx.h5(object))
            }
            TypeDescriptor::Unsigned(_) if attr.is_scalar() => {
                let v = attr.read_scalar::<u64>().map_err(self.ctx.h5(&object))?;
                i64::try_from(v).map_err(|_| {
                    self.ctx
                        .format(object, format!("value {v} does not fit an i64"))
                })
            }
            td => Err(self
                .ctx
                .format(object, format!("expected a scalar integer, found {td}"))),
        }
    }

    /// The string attribute `name` of `/parameters`.
    pub fn parameter_str(&self, name: &str) -> Result<String> {
        self.str_attr("/parameters", name)
    }

    /// Names of the observables (paths below `/observables`, e.g. "temperature",
    /// "msd/tagged"), sorted. Empty if the file has no `/observables`.
    pub fn observable_names(&self) -> Result<Vec<String>> {
        self.series_names("observables")
    }

    /// Names of the time-dependent elements below the root group `/<root>` (paths relative to
    /// it, e.g. "edges" in `/speed_histogram`), sorted; [`Self::observable_names`] is
    /// `series_names("observables")`. Empty if the file has no `/<root>`.
    pub fn series_names(&self, root: &str) -> Result<Vec<String>> {
        let root_path = format!("/{root}");
        check_name(&self.ctx, &format!("group {root_path}"), root, false)?;
        if !self.file.link_exists(root) {
            return Ok(Vec::new());
        }
        let g = self.group(&root_path)?;
        let mut names = Vec::new();
        self.walk_elements(&g, &root_path, "", &mut names)?;
        names.sort();
        Ok(names)
    }

    fn walk_elements(
        &self,
        g: &Group,
        gpath: &str,
        prefix: &str,
        out: &mut Vec<String>,
    ) -> Result<()> {
        let members = g
            .member_names()
            .map_err(self.ctx.h5(format!("group {gpath}")))?;
        for m in members {
            let path = format!("{gpath}/{m}");
            let kind = g
                .loc_type_by_name(&m)
                .map_err(self.ctx.h5(format!("object {path}")))?;
            if kind != LocationType::Group {
                continue;
            }
            let sub = g.group(&m).map_err(self.ctx.h5(format!("group {path}")))?;
            let name = format!("{prefix}{m}");
            if sub.link_exists("value") {
                out.push(name);
            } else {
                self.walk_elements(&sub, &path, &format!("{name}/"), out)?;
            }
        }
        Ok(())
    }

    /// The observable `/observables/<name>`. Fails if its `step`, `time` and `value` lengths
    /// disagree (e.g. a truncated file).
    pub fn observable(&self, name: &str) -> Result<TimeSeries> {
        self.series("observables", name)
    }

    /// The time-dependent element `/<root>/<name>` (value shape (n,) or (n, w)), checked as
    /// [`Self::observable`] checks its own; `observable(name)` is `series("observables", name)`.
    pub fn series(&self, root: &str, name: &str) -> Result<TimeSeries> {
        check_name(&self.ctx, &format!("group /{root}"), root, false)?;
        let path = format!("/{root}/{name}");
        let (step, time, value, shape) = self.element::<f64>(&path)?;
        let width = match shape[..] {
            [_] => 1,
            [_, w] => w,
            _ => {
                return Err(self.ctx.format(
                    format!("dataset {path}/value"),
                    format!("expected shape (n,) or (n, w), found {shape:?}"),
                ))
            }
        };
        Ok(TimeSeries {
            step,
            time,
            value,
            width,
        })
    }

    /// Names of the groups below `/particles`, sorted.
    pub fn particle_groups(&self) -> Result<Vec<String>> {
        if !self.file.link_exists("particles") {
            return Ok(Vec::new());
        }
        let g = self.group("/particles")?;
        let mut names = g.member_names().map_err(self.ctx.h5("group /particles"))?;
        names.sort();
        Ok(names)
    }

    /// Names of the members of `/particles/<group>` (`box`, and the time-dependent elements
    /// written: `position`, `image`, `velocity`), sorted.
    pub fn particle_fields(&self, group: &str) -> Result<Vec<String>> {
        let path = format!("/particles/{group}");
        let g = self.group(&path)?;
        let mut names = g
            .member_names()
            .map_err(self.ctx.h5(&format!("group {path}")))?;
        names.sort();
        Ok(names)
    }

    /// The fixed box of `/particles/<group>`: `box/edges`, either a time-independent (d,)
    /// dataset or a time-dependent element whose rows (one per frame) must all be equal (haff
    /// writes the same edges with every frame). A box that changes between frames, or a
    /// time-dependent one without rows, is a [`H5mdError::Format`] error.
    pub fn box_edges(&self, group: &str) -> Result<Vec<f64>> {
        let path = format!("/particles/{group}/box/edges");
        let object = format!("dataset {path}");
        let kind = if self.file.link_exists(&path) {
            self.file
                .loc_type_by_name(&path)
                .map_err(self.ctx.h5(format!("object {path}")))?
        } else {
            return Err(self.ctx.not_found(object));
        };
        if kind == LocationType::Group {
            let (_, _, value, shape) = self.element::<f64>(&path)?;
            let vobject = format!("dataset {path}/value");
            let d = match shape[..] {
                [_, d] => d,
                _ => {
                    return Err(self.ctx.format(
                        vobject,
                        format!("expected shape (n, d) of a cuboid box, found {shape:?}"),
                    ))
                }
            };
            let (first, rest) = match value.split_at_checked(d) {
                Some(split) if d > 0 => split,
                _ => return Err(self.ctx.format(vobject, "no frames: the box is not known")),
            };
            if let Some(k) = rest.chunks_exact(d).position(|row| {
                row.iter()
                    .zip(first)
                    .any(|(a, b)| a.to_bits() != b.to_bits())
            }) {
                return Err(self.ctx.format(
                    vobject,
                    format!(
                        "the box changes between frames (row {} is {:?}, row 0 {first:?}); \
                         only fixed boxes are read",
                        k + 1,
                        &rest[k * d..(k + 1) * d]
                    ),
                ));
            }
            return Ok(first.to_vec());
        }
        let ds = self.dataset(&path)?;
        if ds.ndim() != 1 {
            return Err(self.ctx.format(
                object,
                format!("expected a 1-D dataset, found shape {:?}", ds.shape()),
            ));
        }
        self.read_f64(&ds, &object)
    }

    /// `/particles/<group>/box@dimension`.
    pub fn box_dimension(&self, group: &str) -> Result<i32> {
        let path = format!("/particles/{group}/box");
        let owner = format!("group {path}");
        let g = self.group(&path)?;
        let object = attr_object("dimension", &owner);
        let attr = self.attr(&g, &owner, "dimension")?;
        self.expect_int(&attr, &object)?;
        if !attr.is_scalar() {
            return Err(self.ctx.format(object, "expected a scalar integer"));
        }
        attr.read_scalar::<i32>().map_err(self.ctx.h5(object))
    }

    /// `/particles/<group>/box@boundary`.
    pub fn box_boundary(&self, group: &str) -> Result<Vec<String>> {
        let path = format!("/particles/{group}/box");
        let owner = format!("group {path}");
        let g = self.group(&path)?;
        let attr = self.attr(&g, &owner, "boundary")?;
        self.read_strings(&attr, &attr_object("boundary", &owner))
    }

    /// The f64 particle field `field` ("position" or "velocity") of `/particles/<group>`.
    pub fn particle_frames(&self, group: &str, field: &str) -> Result<Frames<f64>> {
        self.frames::<f64>(group, field)
    }

    /// The int32 particle field `field` ("image") of `/particles/<group>`.
    pub fn particle_frames_i32(&self, group: &str, field: &str) -> Result<Frames<i32>> {
        self.frames::<i32>(group, field)
    }

    fn frames<T: H5Type + ReadNum>(&self, group: &str, field: &str) -> Result<Frames<T>> {
        let path = format!("/particles/{group}/{field}");
        let (step, time, value, shape) = self.element::<T>(&path)?;
        match shape[..] {
            [_, n_particles, dimension] => Ok(Frames {
                step,
                time,
                value,
                n_particles,
                dimension,
            }),
            _ => Err(self.ctx.format(
                format!("dataset {path}/value"),
                format!("expected shape (n, N, d), found {shape:?}"),
            )),
        }
    }

    // -- helpers --

    /// Reads a time-dependent element: step, time, value (flattened) and the value shape.
    #[allow(clippy::type_complexity)]
    fn element<T: H5Type + ReadNum>(
        &self,
        path: &str,
    ) -> Result<(Vec<i64>, Vec<f64>, Vec<T>, Vec<usize>)> {
        // Look up `value` first, so that a missing element is reported as its value dataset.
        let value_ds = self.dataset(&format!("{path}/value"))?;
        let step_ds = self.dataset(&format!("{path}/step"))?;
        let time_ds = self.dataset(&format!("{path}/time"))?;
        for (ds, name) in [(&step_ds, "step"), (&time_ds, "time")] {
            if ds.ndim() != 1 {
                return Err(self.ctx.format(
                    format!("dataset {path}/{name}"),
                    format!(
                        "expected a 1-D dataset (fixed-interval {name} is not supported), found \
                         shape {:?}",
                        ds.shape()
                    ),
                ));
            }
        }
        let shape = value_ds.shape();
        let n_value = shape.first().copied().unwrap_or(0);
        let (n_step, n_time) = (step_ds.shape()[0], time_ds.shape()[0]);
        if shape.is_empty() || n_step != n_time || n_step != n_value {
            return Err(self.ctx.format(
                format!("group {path}"),
                format!(
                    "inconsistent lengths (truncated file?): step has {n_step} samples, time \
                     {n_time}, value {n_value}"
                ),
            ));
        }
        let step = self.read_i64(&step_ds, &format!("dataset {path}/step"))?;
        let time = self.read_f64(&time_ds, &format!("dataset {path}/time"))?;
        let value = T::read(self, &value_ds, &format!("dataset {path}/value"))?;
        Ok((step, time, value, shape))
    }

    fn group(&self, path: &str) -> Result<Group> {
        let object = format!("group {path}");
        if !self.file.link_exists(path) {
            return Err(self.ctx.not_found(object));
        }
        self.file.group(path).map_err(self.ctx.h5(object))
    }

    fn dataset(&self, path: &str) -> Result<Dataset> {
        let object = format!("dataset {path}");
        if !self.file.link_exists(path) {
            return Err(self.ctx.not_found(object));
        }
        self.file.dataset(path).map_err(self.ctx.h5(object))
    }

    fn attr(&self, loc: &Location, owner: &str, name: &str) -> Result<Attribute> {
        let object = attr_object(name, owner);
        let names = loc.attr_names().map_err(self.ctx.h5(owner.to_owned()))?;
        if !names.iter().any(|n| n == name) {
            return Err(self.ctx.not_found(object));
        }
        loc.attr(name).map_err(self.ctx.h5(object))
    }

    fn str_attr(&self, gpath: &str, name: &str) -> Result<String> {
        let owner = format!("group {gpath}");
        let object = attr_object(name, &owner);
        let g = self.group(gpath)?;
        let attr = self.attr(&g, &owner, name)?;
        if !attr.is_scalar() {
            return Err(self.ctx.format(object, "expected a scalar string"));
        }
        let mut v = self.read_strings(&attr, &object)?;
        v.pop()
            .ok_or_else(|| self.ctx.format(object, "expected a scalar string"))
    }

    fn descriptor(&self, c: &Container, object: &str) -> Result<TypeDescriptor> {
        c.dtype()
            .and_then(|t| t.to_descriptor())
            .map_err(self.ctx.h5(object))
    }

    fn expect_int(&self, c: &Container, object: &str) -> Result<()> {
        match self.descriptor(c, object)? {
            TypeDescriptor::Integer(_) | TypeDescriptor::Unsigned(_) => Ok(()),
            td => Err(self
                .ctx
                .format(object, format!("expected integers, found {td}"))),
        }
    }

    /// Reads a string dataset/attribute (scalar or 1-D) of any HDF5 string type.
    fn read_strings(&self, c: &Container, object: &str) -> Result<Vec<String>> {
        let h5 = || self.ctx.h5(object);
        let fixed = |s: &str| s.trim_end_matches(['\0', ' ']).to_owned();
        match self.descriptor(c, object)? {
            TypeDescriptor::VarLenUnicode => Ok(c
                .read_raw::<VarLenUnicode>()
                .map_err(h5())?
                .iter()
                .map(|s| s.as_str().to_owned())
                .collect()),
            TypeDescriptor::VarLenAscii => Ok(c
                .read_raw::<VarLenAscii>()
                .map_err(h5())?
                .iter()
                .map(|s| s.as_str().to_owned())
                .collect()),
            TypeDescriptor::FixedAscii(n) if n <= 256 => Ok(c
                .read_raw::<FixedAscii<256>>()
                .map_err(h5())?
                .iter()
                .map(|s| fixed(s.as_str()))
                .collect()),
            TypeDescriptor::FixedUnicode(n) if n <= 1024 => Ok(c
                .read_raw::<FixedUnicode<1024>>()
                .map_err(h5())?
                .iter()
                .map(|s| fixed(s.as_str()))
                .collect()),
            td => Err(self
                .ctx
                .format(object, format!("expected a string, found {td}"))),
        }
    }

    fn read_f64(&self, ds: &Dataset, object: &str) -> Result<Vec<f64>> {
        match self.descriptor(ds, object)? {
            TypeDescriptor::Float(_) => ds.read_raw::<f64>().map_err(self.ctx.h5(object)),
            td => Err(self
                .ctx
                .format(object, format!("expected floats, found {td}"))),
        }
    }

    fn read_i64(&self, ds: &Dataset, object: &str) -> Result<Vec<i64>> {
        match self.descriptor(ds, object)? {
            TypeDescriptor::Integer(_)
            | TypeDescriptor::Unsigned(IntSize::U1 | IntSize::U2 | IntSize::U4) => {
                ds.read_raw::<i64>().map_err(self.ctx.h5(object))
            }
            td => Err(self
                .ctx
                .format(object, format!("expected signed integers, found {td}"))),
        }
    }

    fn read_i32(&self, ds: &Dataset, object: &str) -> Result<Vec<i32>> {
        match self.descriptor(ds, object)? {
            TypeDescriptor::Integer(IntSize::U1 | IntSize::U2 | IntSize::U4)
            | TypeDescriptor::Unsigned(IntSize::U1 | IntSize::U2) => {
                ds.read_raw::<i32>().map_err(self.ctx.h5(object))
            }
            td => Err(self.ctx.format(
                object,
                format!("expected integers of at most 32 bits, found {td}"),
            )),
        }
    }
}

/// Element types [`H5mdReader`] reads particle and observable values as (with a type check).
trait ReadNum: Sized {
    fn read(reader: &H5mdReader, ds: &Dataset, object: &str) -> Result<Vec<Self>>;
}

impl ReadNum for f64 {
    fn read(reader: &H5mdReader, ds: &Dataset, object: &str) -> Result<Vec<Self>> {
        reader.read_f64(ds, object)
    }
}

impl ReadNum for i32 {
    fn read(reader: &H5mdReader, ds: &Dataset, object: &str) -> Result<Vec<Self>> {
        reader.read_i32(ds, object)
    }
}
