rule summarize_scan:
    input:
        unpack(scan_files),
        code=package_sources("summarize_scan"),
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
        code=package_sources("summarize_scans"),
    output:
        report(
            "results/summarize_scans/summary.tsv",
            caption="../report/summary.rst",
            category="2. Scans",
        ),
    log:
        "logs/summarize_scans/summary.log",
    benchmark:
        "benchmarks/rule_benchmarks/summarize_scans/summary.tsv"
    script:
        "../scripts/summarize_scans.py"


rule clean_scan:
    input:
        unpack(scan_files),
        code=package_sources("clean_scan"),
    output:
        ply="results/clean_scan/{scan}.ply",
        figures="results/clean_scan/{scan}.json",
    log:
        "logs/clean_scan/{scan}.log",
    benchmark:
        "benchmarks/rule_benchmarks/clean_scan/{scan}.tsv"
    params:
        scan_dir=lambda wc: f"{RAW}/{wc.scan}",
        settings=config["clean"],
    script:
        "../scripts/clean_scan.py"


rule register_scan:
    input:
        meta=lambda wc: f"{RAW}/{wc.scan}/meta.yaml",
        ply="results/clean_scan/{scan}.ply",
        template=f"{config['template']}/template.npz",
        code=package_sources("register_scan"),
    output:
        ply="results/register_scan/{scan}.ply",
        figures="results/register_scan/{scan}.json",
    log:
        "logs/register_scan/{scan}.log",
    benchmark:
        "benchmarks/rule_benchmarks/register_scan/{scan}.tsv"
    params:
        scan_dir=lambda wc: f"{RAW}/{wc.scan}",
        template_dir=template_dir,
        settings=config["register"],
    script:
        "../scripts/register_scan.py"


rule correspond_scan:
    input:
        ply="results/register_scan/{scan}.ply",
        template=f"{config['template']}/template.npz",
        code=package_sources("correspond_scan"),
    output:
        ply="results/correspond_scan/{scan}.ply",
        figures="results/correspond_scan/{scan}.json",
    log:
        "logs/correspond_scan/{scan}.log",
    benchmark:
        "benchmarks/rule_benchmarks/correspond_scan/{scan}.tsv"
    params:
        template_dir=template_dir,
        settings=config["correspond"],
        # the body the scanned kimono was tailored for: its sizing gives the pieces' stretch
        body=scan_body,
        sizing=SIZING,
    script:
        "../scripts/correspond_scan.py"
