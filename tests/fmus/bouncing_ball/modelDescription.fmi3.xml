<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription
  fmiVersion="3.0"
  modelName="bouncing_ball"
  instantiationToken="{3b7c0d6e-5f2a-4c1b-9e8d-bouncing-ball-01}"
  description="Bouncing ball for Model Exchange event tests: state events (bounces), a time event (push at t_push), step events on request; strict about the calling sequence."
  generationTool="testbench tests"
  variableNamingConvention="flat">

  <ModelExchange modelIdentifier="bouncing_ball" needsCompletedIntegratorStep="true"/>

  <UnitDefinitions>
    <Unit name="s"><BaseUnit s="1"/></Unit>
    <Unit name="m"><BaseUnit m="1"/></Unit>
    <Unit name="m/s"><BaseUnit m="1" s="-1"/></Unit>
    <Unit name="m/s2"><BaseUnit m="1" s="-2"/></Unit>
  </UnitDefinitions>

  <DefaultExperiment startTime="0" stopTime="3" stepSize="0.01"/>

  <ModelVariables>
    <Float64 name="time" valueReference="0" causality="independent" variability="continuous" unit="s"/>
    <Float64 name="h" valueReference="1" causality="output" variability="continuous" initial="exact" start="1" reinit="true" unit="m" description="Height"/>
    <Float64 name="der(h)" valueReference="2" causality="local" variability="continuous" initial="calculated" derivative="1" unit="m/s"/>
    <Float64 name="v" valueReference="3" causality="output" variability="continuous" initial="exact" start="0" reinit="true" unit="m/s" description="Velocity, upwards"/>
    <Float64 name="der(v)" valueReference="4" causality="local" variability="continuous" initial="calculated" derivative="3" unit="m/s2"/>
    <Float64 name="g" valueReference="5" causality="parameter" variability="fixed" start="9.81" unit="m/s2"/>
    <Float64 name="e" valueReference="6" causality="parameter" variability="fixed" start="0.7" description="Coefficient of restitution"/>
    <Float64 name="v_min" valueReference="7" causality="parameter" variability="fixed" start="0.5" unit="m/s" description="Rebound speed below which the ball rests"/>
    <Float64 name="t_push" valueReference="8" causality="parameter" variability="fixed" start="-1" unit="s" description="Time event: v += push at t_push (negative: never)"/>
    <Float64 name="push" valueReference="9" causality="parameter" variability="fixed" start="2" unit="m/s"/>
    <Float64 name="step_event_every" valueReference="10" causality="parameter" variability="fixed" start="0" description="Every n-th completedIntegratorStep asks for event mode (0: never)"/>
    <Float64 name="bounces" valueReference="11" causality="output" variability="discrete" initial="calculated"/>
    <Float64 name="step_events_requested" valueReference="12" causality="output" variability="discrete" initial="calculated"/>
    <Float64 name="step_events_served" valueReference="13" causality="output" variability="discrete" initial="calculated"/>
    <Float64 name="z" valueReference="14" causality="local" variability="continuous" initial="calculated" unit="m" description="Event indicator: h, or 1 when resting"/>
  </ModelVariables>

  <ModelStructure>
    <Output valueReference="1" dependencies="1"/>
    <Output valueReference="3" dependencies="3"/>
    <Output valueReference="11" dependencies=""/>
    <Output valueReference="12" dependencies=""/>
    <Output valueReference="13" dependencies=""/>
    <ContinuousStateDerivative valueReference="2" dependencies="3"/>
    <ContinuousStateDerivative valueReference="4" dependencies=""/>
    <InitialUnknown valueReference="2" dependencies="3"/>
    <InitialUnknown valueReference="4" dependencies="5"/>
    <InitialUnknown valueReference="11" dependencies=""/>
    <InitialUnknown valueReference="12" dependencies=""/>
    <InitialUnknown valueReference="13" dependencies=""/>
    <EventIndicator valueReference="14" dependencies="1"/>
  </ModelStructure>

</fmiModelDescription>
