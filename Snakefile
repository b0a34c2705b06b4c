# kimono_pipeline workflow: includes and the final targets only.
from snakemake.utils import min_version

min_version("9.20")


configfile: "config.yaml"


include: "workflow/rules/common.smk"
include: "workflow/rules/scans.smk"
include: "workflow/rules/library.smk"
include: "workflow/rules/bodies.smk"
include: "workflow/rules/report.smk"


rule all:
    input:
        "results/summarize_scans/summary.tsv",
        "results/library/library.npz",
        expand("results/size_body/{body}.json", body=BODY_NAMES),
        expand("results/fit_body/{body}/fit.json", body=BODY_NAMES),
        expand("results/correct_texture/{body}/metrics.json", body=BODY_NAMES),
        expand("results/render_texture/{body}", body=BODY_NAMES),
        "results/report/index.html",
