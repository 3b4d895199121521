# The engine's parts, one folder and one library each, in dependency order (a library is
# added after those it links, so every folder here is built; none is optional).
add_subdirectory(io)          # manitrack::io: input files, atomic outputs, checked stdout
add_subdirectory(registry)    # manitrack::registry: plugin discovery and loading
add_subdirectory(config)      # manitrack::config: INI composition and validation
add_subdirectory(data)        # manitrack::data: BVH, poses, metrics, sensors, sensor CSV, datasets
add_subdirectory(estimator)   # manitrack::estimator: the Estimator interface and the method table
add_subdirectory(schema)      # manitrack::schema: the [model] [data] [train] [tracker] sections, declared once
add_subdirectory(model)       # manitrack::model: the compound model, training, the model file
add_subdirectory(tracking)    # manitrack::tracking: the particle filter and the compound estimator
add_subdirectory(baselines)   # manitrack::baselines: nearest_neighbour, direct_regression
add_subdirectory(evaluation)  # manitrack::scoring, manitrack::evaluation: the protocol and its reports
add_subdirectory(report)      # manitrack::report: BVH motion out, the HTML report
add_subdirectory(app)         # manitrack::app: what the command-line apps share
