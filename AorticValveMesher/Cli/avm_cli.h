/* The avm command-line tool: one sub-command per file (cmd_<name>.c), shared helpers here. */
#ifndef AVM_CLI_H
#define AVM_CLI_H

#include <stdio.h>

#include "avm/avm_core.h"

/* A sub-command: argv[0] is the sub-command's name. Returns the process exit code. */
typedef int (*AvmCommandFn)(int argc, char** argv);

int avm_cmd_template(int argc, char** argv);
int avm_cmd_fit(int argc, char** argv);
int avm_cmd_synth(int argc, char** argv);
int avm_cmd_demo(int argc, char** argv);
int avm_cmd_info(int argc, char** argv);
int avm_cmd_evaluate(int argc, char** argv);
int avm_cmd_export(int argc, char** argv);
int avm_cmd_measure(int argc, char** argv);
int avm_cmd_infer(int argc, char** argv);
int avm_cmd_batch(int argc, char** argv);
int avm_cmd_batch_case(int argc, char** argv);
int avm_cmd_surfaces(int argc, char** argv);

/* Exit codes shared by all commands. */
enum { AVM_EXIT_OK = 0, AVM_EXIT_FAILURE = 1, AVM_EXIT_USAGE = 2 };

/* A context whose AvmLimits are the defaults, raised (or lowered) by the environment variables
 * AVM_MAX_IMAGE_VOXELS, AVM_MAX_IMAGE_DIMENSION, AVM_MAX_MESH_POINTS, AVM_MAX_MESH_CELLS and
 * AVM_MAX_POLYLINE_POINTS; a malformed value ends the process with a usage error. */
AvmContext* avm_cli_context_create(void);

/* Print "avm <command>: error: <message from ctx>" to stderr and return AVM_EXIT_FAILURE
 * (for AVM_ERR_LIMIT, naming the environment variables that raise the limits). */
int avm_cli_report(const char* command, const AvmContext* ctx);

/* Print "avm <command>: error: <formatted>" to stderr and return AVM_EXIT_USAGE. */
int avm_cli_usage_error(const char* command, const char* fmt, ...)
    __attribute__((format(printf, 2, 3)));

/* Option lookup for "--name value" and "--name=value" styles. Returns the value of the
 * option or NULL when absent; sets *missing_value when the option has no value. */
const char* avm_cli_option(int argc, char** argv, const char* name, int* missing_value);

/* Non-zero when the flag "--name" is present. */
int avm_cli_flag(int argc, char** argv, const char* name);

/* Checks every argument starting with "--" is one of the known names (NULL-terminated
 * list of names without the dashes; names ending in '=' take a value). Prints a usage
 * error naming the first unknown option and returns 0 when one is found. */
int avm_cli_check_options(const char* command, int argc, char** argv, const char* const* known);

/* Parse an integer / double option value strictly (whole string, in range). */
int avm_cli_parse_int(const char* command, const char* option, const char* text, long lo, long hi, long* out);
int avm_cli_parse_double(const char* command, const char* option, const char* text, double lo, double hi, double* out);

/* A terminal progress bar on stderr: redrawn in place on a TTY, one line per 10% otherwise. */
typedef struct AvmProgressBar {
  const char* label;
  int is_tty;
  int last_decile;
  double started;
} AvmProgressBar;

void avm_progress_begin(AvmProgressBar* bar, const char* label);
void avm_progress_update(AvmProgressBar* bar, double fraction, const char* detail);
void avm_progress_end(AvmProgressBar* bar, const char* detail);

/* Seconds from a monotonic clock. */
double avm_cli_now(void);

/* Create a directory and its parents (like mkdir -p); 0 on success. */
int avm_cli_mkdirs(const char* path);

/* Print the Verdict quality summary (min/median/mean/max per metric) of a quad mesh;
 * returns 0, or -1 with the failure in ctx. */
struct AvmQuadMesh;
int avm_print_quality_summary(AvmContext* ctx, const struct AvmQuadMesh* mesh, FILE* out);

/* The demo's FE and measurement steps for a (fitted) mesh: writes out_dir/valve_shell.inp,
 * valve_shell.vtu, valve_solid.inp, valve_solid.vtu (2 hex layers) and measurements.json,
 * and appends what it wrote plus the measurement table to summary; 0, or -1 (failure in ctx). */
int avm_demo_fe_and_measure(AvmContext* ctx, const struct AvmQuadMesh* mesh, const char* out_dir, FILE* summary);
/* The demo's network step (demo_infer_step.c): case_dir/ct.nii.gz through avm_infer_run with the
 * shipped model, written to out_dir/predicted.vtp and evaluated against the fitted mesh
 * (out_dir/network_evaluation.json, a table in summary); no model: one "skipped" line. 0 or -1. */
int avm_demo_infer_step(AvmContext* ctx, const char* case_dir, const char* template_path,
                        const struct AvmQuadMesh* fitted, const char* out_dir, FILE* summary);

/* 3D Slicer CLI modules (avm_cli_slicer.c; descriptions in slicer/<command>.xml, embedded at
 * build time). Called first by fit, infer, export and measure: "--xml" prints the description
 * xml and returns 0 with *exit_code 0; otherwise the positional arguments (the parameters the
 * description declares with <index>) become "--positional[i] value", so the command parses one
 * style; an option spelt with underscores where the command's is hyphenated ("--curves_dir",
 * as Slicer passes the XML's <longflag>) is taken as the hyphenated one ("--curves-dir");
 * known is the command's option table (to skip option values). Returns 1 to go on with
 * the rewritten argc and argv (kept until exit), or 0 with *exit_code set (message printed). */
int avm_cli_slicer_args(const char* command, const char* xml, const char* const* known,
                        const char* const* positional, int* argc, char*** argv, int* exit_code);

/* Non-zero when AVM_SLICER_CLI=1 (set by the bin/slicer-modules wrappers): report progress as
 * Slicer's <filter-progress> lines on stdout and keep stderr for errors only (Slicer shows a
 * run that wrote to stderr as "completed with errors"). */
int avm_cli_slicer_mode(void);

/* Print "<filter-progress>fraction</filter-progress>" on stdout and flush. */
void avm_cli_slicer_progress(double fraction);

/* Directory of the shipped resources (Resources/ in the source tree, set at build time,
 * overridable with the AVM_RESOURCES environment variable). */
const char* avm_cli_resources_dir(void);

/* The network `avm infer`, the demo and `avm batch` use when no --model is given (relative to
 * avm_cli_resources_dir(); its sidecar is the same name with .json). One place to change it. */
#define AVM_CLI_DEFAULT_MODEL "Models/avm_unetdisp"
/* The same shape network behind coarse + windowed localisers (any field of view). */
#define AVM_CLI_ANYFOV_MODEL "Models/avm_unetdisp_anyfov"

#endif
