
+
domains/office

 *ôjp