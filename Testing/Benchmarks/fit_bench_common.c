/* The command line and case loop of the stress-cohort benchmarks (fit_bench_common.h). */
#include "fit_bench_common.h"

int fbc_main(int argc, char** argv, const FbcSpec* spec, void (*run_case)(const FbcCase* cs), void* user) {
  if (argc < 2) {
    fprintf(stderr, "%s\n", spec->usage);
    return 2;
  }
  const int count = argc > 2 ? atoi(argv[2]) : spec->default_cases, triangles = argc > 3 ? atoi(argv[3]) : 20000;
  const double noise = argc > 4 ? atof(argv[4]) : spec->default_noise_mm;
  const int first = argc > 5 ? atoi(argv[5]) : 0;
  AvmFitParams params;
  avm_fit_params_default(&params);
  if (!fbc_params(argc, argv, 6, spec->positional, spec->positional_count, &params)) return 2;
  FILE* out = stdout;
  if (!spec->out_is_folder && !(out = fopen(argv[1], "w"))) {
    fprintf(stderr, "%s: cannot write %s\n", spec->name, argv[1]);
    return 1;
  }
  AvmContext* ctx = avm_context_create();
  AvmQuadMesh* templ = NULL;
  if (avm_template_generate(ctx, NULL, NULL, &templ) != AVM_OK) {
    fprintf(stderr, "%s: %s\n", spec->name, avm_context_message(ctx));
    return 1;
  }
  for (int i = first; i < first + count; ++i)
    for (int family = 1; family <= 2; ++family) {
      FbcCase c;
      c.ctx = ctx, c.templ = templ, c.family = family, c.index = i, c.triangles = triangles, c.noise_mm = noise;
      c.params = &params, c.out = out, c.out_path = argv[1], c.user = user;
      AvmFitTargets* t = fsc_make(ctx, family, i, triangles, noise, NULL, &c.info);
      c.targets = t;
      run_case(&c);
      avm_fit_targets_destroy(t);
    }
  if (out != stdout) fclose(out);
  avm_quadmesh_destroy(templ);
  avm_context_destroy(ctx);
  return 0;
}
