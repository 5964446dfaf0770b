<?xml version="1.0"?>
<package format="2">
  <name>drake_tactile</name>
  <version>0.1.0</version>
  <description>Robot and scene models for drake-tactile.</description>
  <maintainer email="drake-tactile@example.org">drake-tactile developers</maintainer>
  <license>BSD-3-Clause</license>
</package>
