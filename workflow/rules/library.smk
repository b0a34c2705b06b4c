rule build_parts:
    input:
        template=f"{config['template']}/template.npz",
        code=package_sources("build_parts"),
    output:
        npz="results/build_parts/parts.npz",
        figures="results/build_parts/parts.json",
    log:
        "logs/build_parts/parts.log",
    benchmark:
        "benchmarks/rule_benchmarks/build_parts/parts.tsv"
    params:
        template_dir=template_dir,
        parts=config["parts"],
    script:
        "../scripts/build_parts.py"


rule build_edge_sets:
    input:
        template=f"{config['template']}/template.npz",
        parts="results/build_parts/parts.npz",
        code=package_sources("build_edge_sets"),
    output:
        npz="results/build_edge_sets/edge_sets.npz",
        figures="results/build_edge_sets/edge_sets.json",
    log:
        "logs/build_edge_sets/edge_sets.log",
    benchmark:
        "benchmarks/rule_benchmarks/build_edge_sets/edge_sets.tsv"
    params:
        template_dir=template_dir,
        parts=config["parts"],
    script:
        "../scripts/build_edge_sets.py"


rule measure_scan:
    input:
        ply="results/correspond_scan/{scan}.ply",
        figures="results/correspond_scan/{scan}.json",
        edge_sets="results/build_edge_sets/edge_sets.npz",
        template=f"{config['template']}/template.npz",
        code=package_sources("measure_scan"),
    output:
        "results/measure_scan/{scan}.json",
    log:
        "logs/measure_scan/{scan}.log",
    benchmark:
        "benchmarks/rule_benchmarks/measure_scan/{scan}.tsv"
    params:
        row=scan_row,
        template_dir=template_dir,
        accept=config["library"]["accept"],
    script:
        "../scripts/measure_scan.py"


# A rejected scan fails its measure_scan job, so this job never starts and the
# library of the last good run stays in place.
rule build_library:
    input:
        plys=expand("results/correspond_scan/{scan}.ply", scan=SCAN_IDS),
        measures=expand("results/measure_scan/{scan}.json", scan=SCAN_IDS),
        parts="results/build_parts/parts.npz",
        edge_sets="results/build_edge_sets/edge_sets.npz",
        template=f"{config['template']}/template.npz",
        code=package_sources("build_library"),
    output:
        npz="results/library/library.npz",
        glb=report(
            "results/library/library.glb", caption="../report/library_glb.rst", category="3. Library"
        ),
        csv=report(
            "results/library/dimensions.csv",
            caption="../report/dimensions.rst",
            category="3. Library",
        ),
        figures="results/library/library.json",
    log:
        "logs/build_library/library.log",
    benchmark:
        "benchmarks/rule_benchmarks/build_library/library.tsv"
    params:
        scans=SCANS,
        base_scan=config["base_scan"],
        template_dir=template_dir,
        # each scan's body: its key rows move it to the template's rows
        sizing=SIZING,
    script:
        "../scripts/build_library.py"
