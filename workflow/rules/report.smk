rule build_report:
    input:
        summary="results/summarize_scans/summary.tsv",
        clean=expand("results/clean_scan/{scan}.json", scan=SCAN_IDS),
        register=expand("results/register_scan/{scan}.json", scan=SCAN_IDS),
        correspond=expand("results/correspond_scan/{scan}.json", scan=SCAN_IDS),
        measure=expand("results/measure_scan/{scan}.json", scan=SCAN_IDS),
        dimensions="results/library/dimensions.csv",
        library="results/library/library.json",
        fits=expand("results/fit_body/{body}/fit.json", body=BODY_NAMES),
        metrics=expand("results/correct_texture/{body}/metrics.json", body=BODY_NAMES),
        renders=expand("results/render_texture/{body}", body=BODY_NAMES),
        figures=FIGURE_JSONS,
        code=package_sources("build_report"),
    output:
        report(
            "results/report/index.html",
            caption="../report/index.rst",
            category="1. Report page",
        ),
    log:
        "logs/build_report/report.log",
    benchmark:
        "benchmarks/rule_benchmarks/build_report/report.tsv"
    params:
        scans=SCAN_IDS,
        bodies=BODY_NAMES,
    script:
        "../scripts/build_report.py"
