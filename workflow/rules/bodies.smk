rule size_body:
    input:
        code=package_sources("size_body"),
    output:
        "results/size_body/{body}.json",
    log:
        "logs/size_body/{body}.log",
    benchmark:
        "benchmarks/rule_benchmarks/size_body/{body}.tsv"
    params:
        body=body_params,
        sizing=SIZING,
    script:
        "../scripts/size_body.py"


rule fit_body:
    input:
        library="results/library/library.npz",
        code=package_sources("fit_body"),
    output:
        ply="results/fit_body/{body}/kimono.ply",
        glb="results/fit_body/{body}/kimono.glb",
        figures=report(
            "results/fit_body/{body}/fit.json",
            caption="../report/fit.rst",
            category="4. Bodies",
            subcategory="{body}",
            labels={"body": "{body}", "file": "fit.json"},
        ),
    log:
        "logs/fit_body/{body}.log",
    benchmark:
        "benchmarks/rule_benchmarks/fit_body/{body}.tsv"
    params:
        body=body_params,
        parts=config["parts"],
        fit=config["fit"],
        sizing=SIZING,
    script:
        "../scripts/fit_body.py"


rule correct_texture:
    input:
        ply="results/fit_body/{body}/kimono.ply",
        library="results/library/library.npz",
        template=f"{config['template']}/template.npz",
        code=package_sources("correct_texture"),
    output:
        obj="results/correct_texture/{body}/kimono.obj",
        mtl="results/correct_texture/{body}/kimono.mtl",
        png="results/correct_texture/{body}/bolt.png",
        glb="results/correct_texture/{body}/kimono.glb",
        ply="results/correct_texture/{body}/kimono.ply",
        uv="results/correct_texture/{body}/uv_corners.npy",
        figures=report(
            "results/correct_texture/{body}/metrics.json",
            caption="../report/metrics.rst",
            category="4. Bodies",
            subcategory="{body}",
            labels={"body": "{body}", "file": "metrics.json"},
        ),
    log:
        "logs/correct_texture/{body}.log",
    benchmark:
        "benchmarks/rule_benchmarks/correct_texture/{body}.tsv"
    params:
        body=body_params,
        template_dir=template_dir,
        texture=config["texture"],
        sizing=SIZING,
        parts=config["parts"],
        fit=config["fit"],
    script:
        "../scripts/correct_texture.py"


rule render_texture:
    input:
        ply="results/fit_body/{body}/kimono.ply",
        corrected="results/correct_texture/{body}/kimono.ply",
        uv="results/correct_texture/{body}/uv_corners.npy",
        library="results/library/library.npz",
        code=package_sources("render_texture"),
    output:
        report(
            directory("results/render_texture/{body}"),
            patterns=["{name}.png"],
            caption="../report/renders.rst",
            category="5. Renders",
            subcategory="{body}",
            labels={"body": "{body}", "image": "{name}"},
        ),
    log:
        "logs/render_texture/{body}.log",
    benchmark:
        "benchmarks/rule_benchmarks/render_texture/{body}.tsv"
    params:
        px_per_cm=config["texture"]["render_px_per_cm"],
        patterns=config["texture"]["render_patterns"],
    script:
        "../scripts/render_texture.py"
