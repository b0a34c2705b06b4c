rule summarize_scan:
    input:
        unpack(scan_files),
        code=PACKAGE,
    output:
        "results/summarize_scan/{scan}.json",
    log:
        "logs/summarize_scan/{scan}.log",
    benchmark:
        "benchmarks/rule_benchmarks/summarize_scan/{scan}.tsv"
    params:
        scan_dir=lambda wc: f"{RAW}/{wc.scan}",
    script:
        "../scripts/summarize_scan.py"


rule summarize_scans:
    input:
        summaries=expand("results/summarize_scan/{scan}.json", scan=SCAN_IDS),
        manifest=config["manifest"],
        code=PACKAGE,
    output:
        "results/summarize_scans/summary.tsv",
    log:
        "logs/summarize_scans/summary.log",
    benchmark:
        "benchmarks/rule_benchmarks/summarize_scans/summary.tsv"
    script:
        "../scripts/summarize_scans.py"
