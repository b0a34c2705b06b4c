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
