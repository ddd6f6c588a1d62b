# The controller alone (controller/controller.h): hand-written event
# sequences against a scripted WorldView, asserting on the commands.
fleetpick_test(NAME controller_test SOURCES controller_test.cpp DEPS fleetpick::controller)
