rule size_body:
    input:
        code=PACKAGE,
    output:
        "results/size_body/{body}.json",
    log:
        "logs/size_body/{body}.log",
    benchmark:
        "benchmarks/rule_benchmarks/size_body/{body}.tsv"
    params:
        body=body_params,
        bolt_width=config["sizing"]["bolt_width"],
        formulas=config["sizing"].get("formulas", {}),
    script:
        "../scripts/size_body.py"


rule fit_body:
    input:
        library="results/library/library.npz",
        code=PACKAGE,
    output:
        ply="results/fit_body/{body}/kimono.ply",
        glb="results/fit_body/{body}/kimono.glb",
        figures="results/fit_body/{body}/fit.json",
    log:
        "logs/fit_body/{body}.log",
    benchmark:
        "benchmarks/rule_benchmarks/fit_body/{body}.tsv"
    params:
        body=body_params,
        parts=config["parts"],
        fit=config["fit"],
        sizing={
            "bolt_width": config["sizing"]["bolt_width"],
            "formulas": config["sizing"].get("formulas", {}),
        },
    script:
        "../scripts/fit_body.py"
