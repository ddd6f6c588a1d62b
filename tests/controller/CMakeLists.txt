# The controller alone (controller/controller.h): hand-written event
# sequences against a scripted WorldView, asserting on the commands.
fleetpick_test(NAME controller_test SOURCES controller_test.cpp DEPS fleetpick::controller)

# Picker position estimates (controller/picker_estimator.h).
fleetpick_test(NAME picker_estimator_test SOURCES picker_estimator_test.cpp DEPS fleetpick::controller)
