<?xml version="1.0" encoding="UTF-8"?>
<fmiBuildDescription fmiVersion="3.0">
  <BuildConfiguration modelIdentifier="pid_controller" description="PID controller, FMI 3.0 Co-Simulation; link with the C math library (-lm)">
    <SourceFileSet language="C99">
      <SourceFile name="model.c"/>
      <SourceFile name="model_api.c"/>
      <SourceFile name="fmi3_api.c"/>
    </SourceFileSet>
    <Library name="m" description="C math library (fmin, fmax)"/>
  </BuildConfiguration>
</fmiBuildDescription>
